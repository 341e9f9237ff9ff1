"""Hostile input to the ``mac`` command line (issue 9, section 3, "No traceback, no hang").

Writes every case's system file into a temporary folder, runs ``python -m mac`` on it with
a timeout, and prints a markdown table: the exit code, the number of stderr lines, the
last stderr line and the wall time.  Every case should end with exit 2 (130 for Ctrl-C) and
one line (the SO-100 with orientation none is valid input and verifies: exit 0).  Run from
anywhere: ``python benchmarks/hostile_cases.py [--laws | --old] [WORDS...]`` (only the cases
whose label has one of the words; ``--laws`` only issue 24's cases, the laws' inputs, the
--scheduler probe and the output paths, tests/test_hostile_input_laws.py; ``--old`` only the
others).  HOSTILE_TIMEOUT=SECONDS sets the timeout per case (120).
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ERD = "package://example-robot-data/robots"
TIMEOUT = float(os.environ.get("HOSTILE_TIMEOUT", "120"))

ROW = "{a: 0.5, alpha: 0, m: 1.0, r: [-0.25, 0, 0], I: [0.01, 0.02, 0.02]}"
ARM = f"[{{name: a, dh: [{ROW}, {ROW}, {ROW}]}}]"
PLANAR = f"name: p\narms: {ARM}\ntask: {{orientation: planar}}\n"


def doc(extra: str = "", name: str = "x", arms: str = ARM, orientation: str = "planar") -> str:
    """A valid planar 3-link system file with `extra` appended."""
    return f"name: {name}\narms: {arms}\ntask: {{orientation: {orientation}}}\n{extra}"


def arm_with(row: str) -> str:
    """ARM with its first DH row replaced by `row`."""
    return f"[{{name: a, dh: [{row}, {ROW}, {ROW}]}}]"


def alias_bomb() -> str:
    """Nine levels of nine aliases as arm 0: expanding it gives 9^9 strings (about 380 bytes)."""
    levels = ['&a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for prev, cur in zip("abcdefgh", "bcdefghi"):
        levels.append(f"&{cur} [" + ",".join([f"*{prev}"] * 9) + "]")
    return "name: x\narms: [[" + ", ".join(levels) + "]]\n"


def urdf(axis: str = "0 0 1", mimic: bool = False, broken: bool = False) -> str:
    """A two-link URDF; optionally a zero axis, a mimic joint, or a missing child link."""
    link = lambda n: (f'<link name="{n}"><inertial><mass value="1"/><origin xyz="0 0 0.1"/>'
                      '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>'
                      '</inertial></link>')
    lim = '<limit lower="-1" upper="1" effort="10" velocity="1"/>'
    child = "nowhere" if broken else "l2"
    return (f'<robot name="two">{link("base")}{link("l1")}{link("l2")}'
            f'<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>'
            f'<axis xyz="0 0 1"/>{lim}</joint>'
            f'<joint name="j2" type="revolute"><parent link="l1"/><child link="{child}"/>'
            f'<origin xyz="0 0 0.3"/><axis xyz="{axis}"/>{lim}'
            + ('<mimic joint="j1" multiplier="2"/>' if mimic else "") + '</joint></robot>')


def urdf_doc(file: str, tip: str = "l2", root: str | None = None) -> str:
    r = f", root: {root}" if root else ""
    return f"name: x\narms: [{{name: a, urdf: {file}, tip: {tip}{r}}}]\ntask: {{orientation: none}}\n"


# (label, command, files {name: text or bytes}, system argument)
CASES: list[tuple[str, list[str], dict[str, str | bytes]]] = [
    ("non-UTF-8 file", ["verify", "latin1.yaml"], {"latin1.yaml": "name: caf\xe9\narms: []\n".encode("latin-1")}),
    ("/dev/zero", ["verify", "/dev/zero"], {}),
    ("/dev/urandom", ["verify", "/dev/urandom"], {}),
    ("FIFO", ["verify", "fifo.yaml"], {"fifo.yaml": None}),
    ("directory", ["verify", "adir"], {"adir": "DIR"}),
    ("file over 1 MiB", ["verify", "big.yaml"], {"big.yaml": doc("#" + "x" * 1_100_000 + "\n")}),
    ("alias bomb (9^9 strings in 341 bytes)", ["verify", "bomb.yaml"], {"bomb.yaml": alias_bomb()}),
    ("duplicate key", ["verify", "dup.yaml"], {"dup.yaml": doc("name: y\n")}),
    ("9**64 tower", ["verify", "pow.yaml"], {"pow.yaml": doc('gravity: [0, 0, "((((9**64)**64)**64)**64)**64"]\n')}),
    ("sin(10**64 tower)", ["verify", "sin.yaml"], {"sin.yaml": doc('gravity: [0, 0, "sin((((10**64)**64)**64)**64)"]\n')}),
    ("lq.horizon: 1e-300", ["compile", "h.yaml", "-o", "out_h"], {"h.yaml": doc("controller: {lq: {horizon: 1e-300}}\n")}),
    ("reversed qlim", ["verify", "qlim.yaml"], {"qlim.yaml": doc(arms=arm_with("{a: 0.5, alpha: 0, m: 1, r: [0, 0, 0], I: [0.01, 0.01, 0.01], qlim: [1, -1]}"))}),
    ("omega_n: 1e200", ["compile", "w1.yaml", "-o", "out_w1"], {"w1.yaml": doc("controller: {poles: {omega_n: 1e200}}\n")}),
    ("omega_n: 1e150", ["compile", "w2.yaml", "-o", "out_w2"], {"w2.yaml": doc("controller: {poles: {omega_n: 1e150}}\n")}),
    ("lq.q: 1e308", ["compile", "q.yaml", "-o", "out_q"], {"q.yaml": doc("controller: {lq: {q: 1e308}}\n")}),
    ("lq.r: 1e-308", ["compile", "r.yaml", "-o", "out_r"], {"r.yaml": doc("controller: {lq: {r: 1e-308}}\n")}),
    ("gravity: 1e308", ["verify", "g.yaml"], {"g.yaml": doc("gravity: [0, 0, 1e308]\n")}),
    ("mass 1e300", ["verify", "m.yaml"], {"m.yaml": doc(arms=arm_with("{a: 0.5, alpha: 0, m: 1e300, r: [0, 0, 0], I: [0.01, 0.01, 0.01]}"))}),
    ("inertia breaks triangle inequality", ["verify", "tri.yaml"], {"tri.yaml": doc(arms=arm_with("{a: 0.5, alpha: 0, m: 1, r: [0, 0, 0], I: [0.01, 0.01, 0.05]}"), orientation="none")}),
    ("zero URDF joint axis", ["verify", "zaxis.yaml"], {"zaxis.yaml": urdf_doc("zero.urdf"), "zero.urdf": urdf(axis="0 0 0")}),
    ("name: _x", ["verify", "n1.yaml"], {"n1.yaml": doc(name="_x")}),
    ("name: mac_eval", ["verify", "n2.yaml"], {"n2.yaml": doc(name="mac_eval")}),
    ("name: MAC_zero", ["verify", "n3.yaml"], {"n3.yaml": doc(name="MAC_zero")}),
    ("name: math", ["verify", "n4.yaml"], {"n4.yaml": doc(name="math")}),
    ("name: stdint", ["verify", "n5.yaml"], {"n5.yaml": doc(name="stdint")}),
    ("name: main", ["verify", "n6.yaml"], {"n6.yaml": doc(name="main")}),
    ("name: alignas (C23 keyword)", ["verify", "n7.yaml"], {"n7.yaml": doc(name="alignas")}),
    ("name of 41 characters", ["verify", "n8.yaml"], {"n8.yaml": doc(name="a" * 41)}),
    ("arm name: mac_zero", ["verify", "n9.yaml"], {"n9.yaml": doc(arms=ARM.replace("name: a", "name: mac_zero"))}),
    ("internal_wrench in task_space", ["verify", "iw.yaml"], {"iw.yaml": doc("controller: {internal_wrench: free}\n")}),
    ("load_weights in task_space", ["verify", "lw.yaml"], {"lw.yaml": doc("controller: {load_weights: 2}\n")}),
    ("simulate --rate 7", ["simulate", str(ROOT / "examples/puma560.yaml"), "--rate", "7", "-o", "out_s1"], {}),
    ("simulate --perturbation -2", ["simulate", str(ROOT / "examples/puma560.yaml"), "--perturbation", "-2", "-o", "out_s2"], {}),
    ("simulate --plot /missing/x.png", ["simulate", str(ROOT / "examples/puma560.yaml"), "--plot", "/missing/x.png", "-o", "out_s3"], {}),
    ("bench --iterations 0", ["bench", str(ROOT / "examples/puma560.yaml"), "--iterations", "0", "--no-reference"], {}),
    ("verify --states 0", ["verify", str(ROOT / "examples/puma560.yaml"), "--states", "0"], {}),
    ("Ctrl-C during simulate", ["simulate", str(ROOT / "examples/puma560.yaml"), "-o", "out_int"], {"SIGINT": "3"}),
    ("URDF tip = link and joint name (SO-100 gripper), zyx", ["verify", "so100.yaml"],
     {"so100.yaml": f"name: so\narms: [{{name: a, urdf: {ERD}/so_arm_description/urdf/so100.urdf, tip: gripper}}]\ntask: {{orientation: zyx}}\n"}),
    ("same, orientation none (5 joints, 3 outputs: valid)", ["verify", "so100n.yaml", "--states", "20"],
     {"so100n.yaml": urdf_doc(f"{ERD}/so_arm_description/urdf/so100.urdf", "gripper")}),
    ("URDF tip not below root (Baxter head)", ["verify", "baxter.yaml"],
     {"baxter.yaml": urdf_doc(f"{ERD}/baxter_description/urdf/baxter.urdf", "head", "left_arm_mount")}),
    ("URDF mimic joint on the chain", ["verify", "mimic.yaml"], {"mimic.yaml": urdf_doc("mimic.urdf"), "mimic.urdf": urdf(mimic=True)}),
    ("URDF urdfdom parse error", ["verify", "broken.yaml"], {"broken.yaml": urdf_doc("broken.urdf"), "broken.urdf": urdf(broken=True)}),
    ("3 outputs for 2 joints (orientation none)", ["compile", "few.yaml", "-o", "out_few"],
     {"few.yaml": f"name: few\narms: [{{name: a, dh: [{ROW}, {ROW}]}}]\ntask: {{orientation: none}}\n"}),
    ("verify: more outputs than joints", ["verify", "few.yaml"],
     {"few.yaml": f"name: few\narms: [{{name: a, dh: [{ROW}, {ROW}]}}]\ntask: {{orientation: none}}\n"}),
]


# ----------------------------------------------------------------------------- issue 24, items 4-7
# (the laws' inputs: a surface's expressions, the sliding gains, motors and stiffness, the
# command line's --scheduler and output paths).  The files are the examples with one edit.

def ex(name: str, *edits: tuple[str, str]) -> str:
    """examples/NAME.yaml with each (old, new) replaced (old must occur)."""
    text = (ROOT / "examples" / f"{name}.yaml").read_text()
    for old, new in edits:
        assert old in text, (name, old)
        text = text.replace(old, new, 1)
    return text


CIRCLE_PHI = "surface: sqrt(x**2 + y**2) - 1"
CIRCLE_COORDS = 'coordinates: ["-sqrt(x**2 + y**2) * atan2(y, x)", "yaw"]'


def circle(surface: str | None = None, coord0: str | None = None, *edits: tuple[str, str]) -> str:
    """examples/two_planar3_circle.yaml with Phi and/or the first coordinate replaced."""
    e = list(edits)
    if surface is not None:
        e.append((CIRCLE_PHI, f'surface: "{surface}"'))
    if coord0 is not None:
        e.append((CIRCLE_COORDS, f'coordinates: ["{coord0}", "yaw"]'))
    return ex("two_planar3_circle", *e)


def sparse_urdf(size: int) -> bytes:
    """Marks a file to be made sparse: `size` bytes, a URDF header and zeros (no disk)."""
    return b"SPARSE:%d" % size


PUMA = str(ROOT / "examples/puma560.yaml")
CAMPAIGN = ["campaign", PUMA, "--samples", "2", "--param-error", "0.1", "--workers", "1", "--quiet"]

# (label, command, files); "{HTTP}" and "{ODD}" in a command are the addresses of servers this
# script starts on 127.0.0.1: a plain HTTP server, and one answering every connection with
# 8 bytes of 0xff (a frame length of 1.8e19 to a Dask client)
LAW_CASES: list[tuple[str, list[str], dict[str, str | bytes]]] = [
    # item 4
    ("--scheduler at an HTTP server", [*CAMPAIGN, "--scheduler", "tcp://{HTTP}"], {}),
    ("--scheduler at a server answering 0xff bytes", [*CAMPAIGN, "--scheduler", "tcp://{ODD}"], {}),
    # item 5: surface and coordinate expressions
    ("surface x/0 + sqrt(x**2+y**2) - 1", ["compile", "s1.yaml", "-o", "out_s1"], {"s1.yaml": circle("x/0 + sqrt(x**2 + y**2) - 1")}),
    ("surface ... + acos(2)", ["compile", "s2.yaml", "-o", "out_s2"], {"s2.yaml": circle("sqrt(x**2 + y**2) - 1 + acos(2)")}),
    ("surface ... + sqrt(-1)", ["compile", "s3.yaml", "-o", "out_s3"], {"s3.yaml": circle("sqrt(x**2 + y**2) - 1 + sqrt(-1)")}),
    ("coordinate x/0", ["compile", "c1.yaml", "-o", "out_c1"], {"c1.yaml": circle(None, "x/0")}),
    ("surface x**x**x + y - 1", ["compile", "s4.yaml", "-o", "out_s4"], {"s4.yaml": circle("x**x**x + y - 1")}),
    ("surface sqrt(x) + y - 1", ["compile", "s5.yaml", "-o", "out_s5"], {"s5.yaml": circle("sqrt(x) + y - 1")}),
    ("coordinate log(x)", ["compile", "c2.yaml", "-o", "out_c2"], {"c2.yaml": circle(None, "log(x)")}),
    ("surface tan(x + pi/2) + y - 1", ["compile", "s6.yaml", "-o", "out_s6"], {"s6.yaml": circle("tan(x + pi/2) + y - 1")}),
    ("coordinate tan(pitch + pi/2)", ["compile", "c3.yaml", "-o", "out_c3"],
     {"c3.yaml": ex("two_puma560_slide", ("coordinates: [x, y, yaw, pitch, roll]", 'coordinates: [x, y, yaw, "tan(pitch + pi/2)", roll]'))}),
    # item 5: numbers
    ("sliding.boundary: 1e-320", ["compile", "b.yaml", "-o", "out_b"],
     {"b.yaml": circle(None, None, ("boundary: [0.005, 0.005, 0.005]", "boundary: [1e-320, 1e-320, 1e-320]"))}),
    ("torque_constant: 1e-300", ["compile", "kt.yaml", "-o", "out_kt"],
     {"kt.yaml": ex("ur5_voltage", ("torque_constant: 0.13", "torque_constant: 1e-300"))}),
    ("joint_stiffness: 1e-300", ["compile", "k.yaml", "-o", "out_k"],
     {"k.yaml": ex("two_planar3_flexible", ("joint_stiffness: 2.0e4", "joint_stiffness: 1e-300"))}),
    ("simulate.rate: 1e-300", ["simulate", "rate.yaml", "-o", "out_rate"],
     {"rate.yaml": ex("two_planar3_flexible", ("rate: 10000", "rate: 1e-300"))}),
    ("leader_follower force_integral: true", ["compile", "lf.yaml", "-o", "out_lf"],
     {"lf.yaml": ex("two_ur5_leader_follower", ("  leader: left\n", "  leader: left\n  force_integral: true\n"))}),
    ("simulate.plant.object.mass: 1e6", ["simulate", "pm.yaml", "-o", "out_pm"],
     {"pm.yaml": circle(None, None, ("object: {mass: 40.0,", "object: {mass: 1.0e6,"))}),
    ("hybrid environment stiffness: 1e9", ["simulate", "hs.yaml", "-o", "out_hs"],
     {"hs.yaml": ex("ur5_hybrid", ("stiffness: 20000", "stiffness: 1.0e9"))}),
    ("mac report with the hybrid stiffness 1e9", ["report", "hs.yaml", "-o", "hs.html", "--sections", "simulate", "--no-bench"],
     {"hs.yaml": ex("ur5_hybrid", ("stiffness: 20000", "stiffness: 1.0e9"))}),
    ("300 MB URDF", ["verify", "bigurdf.yaml"], {"bigurdf.yaml": urdf_doc("big.urdf"), "big.urdf": sparse_urdf(300_000_000)}),
    ("symlink-loop URDF", ["verify", "loop.yaml"], {"loop.yaml": urdf_doc("loop_a.urdf"), "loop_a.urdf": b"LINK:loop_b.urdf",
                                                     "loop_b.urdf": b"LINK:loop_a.urdf"}),
    # item 6: output written at the end
    ("campaign --out /dev/full", [*CAMPAIGN, "--out", "/dev/full"], {}),
    ("campaign --out /proc/x.json", [*CAMPAIGN, "--out", "/proc/x.json"], {}),
    ("report -o /proc/r.html", ["report", PUMA, "-o", "/proc/r.html", "--sections", "system", "--no-bench"], {}),
    # item 7: wrong successes
    ("sliding.R: 1e9 without simulate.object_pose", ["compile", "rr.yaml", "-o", "out_rr"],
     {"rr.yaml": circle(None, None, ("R: [1000, 1000, 3000]", "R: [1.0e9, 1000, 3000]"), ("  object_pose: [0, 1, 0]\n", ""))}),
    ("surface cosh(900*x) + y - 2", ["compile", "ch.yaml", "-o", "out_ch"], {"ch.yaml": circle("cosh(900*x) + y - 2")}),
    ("surface (x**64)**64 + y - 1", ["compile", "x64.yaml", "-o", "out_x64"], {"x64.yaml": circle("(x**64)**64 + y - 1")}),
    ("surface Phi = yaw", ["compile", "yaw.yaml", "-o", "out_yaw"],
     {"yaw.yaml": circle("yaw", None, (CIRCLE_COORDS, 'coordinates: ["x", "y"]'))}),
    ("inductance: 5e-324", ["compile", "L.yaml", "-o", "out_L"],
     {"L.yaml": ex("ur5_voltage", ("inductance: 0.6e-3", "inductance: 5e-324"))}),
]
CASES += LAW_CASES


def run(label: str, cmd: list[str], files: dict, work: Path) -> tuple[int | str, int, str, float]:
    """Run one case in `work`; returns (exit code, stderr lines, last stderr line, seconds)."""
    files = dict(files)
    delay = files.pop("SIGINT", None)
    for name, text in files.items():
        p = work / name
        if text is None:
            if not p.exists():
                os.mkfifo(p)
        elif text == "DIR":
            p.mkdir(exist_ok=True)
        elif isinstance(text, bytes) and text.startswith(b"SPARSE:"):
            with open(p, "wb") as f:  # a sparse file: its size on disk is one block
                f.write(b'<robot name="big">')
                f.truncate(int(text[7:]))
        elif isinstance(text, bytes) and text.startswith(b"LINK:"):
            if not p.is_symlink():
                p.symlink_to(text[5:].decode())
        else:
            p.write_bytes(text if isinstance(text, bytes) else text.encode())
    argv = [sys.executable, "-m", "mac", *(c.format(**SERVERS) if "{" in c else c for c in cmd)]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    t0 = time.perf_counter()
    proc = subprocess.Popen(argv, cwd=work, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, env=env)
    try:
        if delay is not None:
            time.sleep(float(delay))
            t0 = time.perf_counter()
            proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=TIMEOUT)
        rc: int | str = proc.returncode
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
        rc = f"timeout {TIMEOUT:g} s"
    dt = time.perf_counter() - t0
    lines = err.strip().splitlines()
    return rc, len(lines), (lines[-1] if lines else ""), dt


SERVERS: dict[str, str] = {}


def start_servers() -> None:
    """A plain HTTP server and a server answering 8 bytes of 0xff, on 127.0.0.1 (daemon
    threads: they end with this script)."""
    import http.server
    import socketserver
    import threading

    class Odd(socketserver.BaseRequestHandler):
        def handle(self):
            self.request.sendall(b"\xff" * 8)
            time.sleep(30)

    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args):
            pass

    http_srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Quiet)
    odd_srv = socketserver.ThreadingTCPServer(("127.0.0.1", 0), Odd)
    for name, srv in (("HTTP", http_srv), ("ODD", odd_srv)):
        srv.daemon_threads = True
        threading.Thread(target=srv.serve_forever, daemon=True).start()
        SERVERS[name] = f"127.0.0.1:{srv.server_address[1]}"


def main() -> int:
    only = sys.argv[1:]
    cases = CASES
    if only[:1] in (["--laws"], ["--old"]):  # issue 24's cases alone, or the others
        cases = [c for c in CASES if (c in LAW_CASES) == (only[0] == "--laws")]
        only = only[1:]
    start_servers()
    print("| case | exit | stderr lines | message (last stderr line) | wall time |")
    print("|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for label, cmd, files in cases:
            if only and not any(o.lower() in label.lower() for o in only):
                continue
            rc, n, last, dt = run(label, cmd, files, work)
            msg = last.replace(str(ROOT) + "/", "").replace("|", "\\|")
            print(f"| {label} | {rc} | {n} | `{msg}` | {dt:.2f} s |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
