"""`mac report`: one self-contained HTML file (issue 12, section 4).

The report of a small case (UR5, short runs, no bench, a tiny campaign when mac.campaign is
importable) is parsed with the standard library's html.parser: every section heading is
there, every <img> is an embedded PNG that decodes to a nonzero image, nothing points outside
the file, the model check's numbers are mac's model against Pinocchio recomputed in the
test, and the footprint's the objects' ELF sections.  Bad input exits 2 in one line
and leaves no file (nor a temporary beside it); the laws beyond the rigid arm and the paper's
PUMA 560 are in the slow tier.
"""
from __future__ import annotations

import base64
import importlib.util
import io
import json
import re
import shutil
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from mac.cli import main
from mac.report import SECTIONS, build_report

from conftest import EXAMPLES

UR5 = str(EXAMPLES / "ur5.yaml")
STATES = 30
HAS_CAMPAIGN = importlib.util.find_spec("mac.campaign") is not None
PNG = b"\x89PNG\r\n\x1a\n"


class _Page(HTMLParser):
    """Headings (id, text), images' src, every src/href, and each section's table cells."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.h2: list[tuple[str, str]] = []
        self.imgs: list[str] = []
        self.links: list[str] = []
        self.tables: dict[str, list[list[list[str]]]] = {}
        self._in_h2 = False
        self._section = None
        self._row = None
        self._cell = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for k in ("src", "href"):
            if k in a:
                self.links.append(a[k])
        if tag == "h2":
            self._in_h2 = True
            self._section = a.get("id")
            self.h2.append((a.get("id"), ""))
        elif tag == "img":
            self.imgs.append(a.get("src", ""))
        elif tag == "table":
            self.tables.setdefault(self._section, []).append([])
        elif tag == "tr":
            self._row = []
        elif tag in ("td", "th"):
            self._cell = ""

    def handle_endtag(self, tag):
        if tag == "h2":
            self._in_h2 = False
        elif tag in ("td", "th") and self._row is not None:
            self._row.append(self._cell.strip())
            self._cell = None
        elif tag == "tr" and self._row is not None:
            self.tables[self._section][-1].append(self._row)
            self._row = None

    def handle_data(self, data):
        if self._in_h2:
            i, t = self.h2[-1]
            self.h2[-1] = (i, t + data)
        if self._cell is not None:
            self._cell += data


def parse(path: Path) -> _Page:
    p = _Page()
    p.feed(path.read_text(encoding="utf-8"))
    p.close()
    return p


def check_images(page: _Page) -> None:
    """Every image an embedded PNG that matplotlib decodes to a nonzero picture."""
    from matplotlib.image import imread

    assert page.imgs
    for src in page.imgs:
        assert src.startswith("data:image/png;base64,"), src[:60]
        raw = base64.b64decode(src.split(",", 1)[1], validate=True)
        assert raw[:8] == PNG
        img = imread(io.BytesIO(raw), format="png")
        assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100
        assert img.std() > 0  # not a blank canvas


def check_offline(page: _Page, path: Path) -> None:
    """No external resource: every src is data:, every href an anchor in the file."""
    for link in page.links:
        assert link.startswith(("data:image/png;base64,", "#")), link[:80]
    text = path.read_text(encoding="utf-8")
    assert not re.search(r"(src|href)\s*=\s*['\"]?\s*(https?:)?//", text)
    assert "<script" not in text and "<link" not in text


@pytest.fixture(scope="module")
def ur5_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "ur5.html"
    kw = dict(campaign=3, workers=1) if HAS_CAMPAIGN else {}
    r = build_report(UR5, out, states=STATES, duration=0.3, bench=False, **kw)
    return r, parse(out)


def test_every_section_present(ur5_report):
    r, page = ur5_report
    assert [i for i, _ in page.h2] == list(SECTIONS)
    for (i, text), (key, heading) in zip(page.h2, SECTIONS.items()):
        assert text.endswith(heading), (text, heading)
    assert r.ok and r.path.stat().st_size > 10_000
    html = r.path.read_text()
    assert "Skipped (--no-bench)" in html
    assert "No published table applies" in html  # the UR5 is not the paper's arm
    # the system section: the arm's joints, actuation and relative degrees
    cells = [c for t in page.tables["system"] for row in t for c in row]
    assert "shoulder_pan_joint" in cells and "wrist_3_joint" in cells
    assert "torque (controller.input torque)" in html
    assert page.tables["system"][1][1:] == [[n, "2"] for n in ("x", "y", "z", "yaw", "pitch", "roll")]


def _elf32_sizes(path: Path) -> tuple[dict[str, int], dict[str, int]]:
    """An ELF32 little-endian object's allocated bytes by kind, read from its section headers
    (flags, not names: text = ALLOC + EXECINSTR, rodata = ALLOC alone, data = ALLOC + WRITE
    PROGBITS, bss = ALLOC + WRITE NOBITS), and its symbols' sizes: the ELF format written out
    here, independent of mac.build (which reads arm-none-eabi-size / nm)."""
    import struct

    b = path.read_bytes()
    assert b[:4] == b"\x7fELF" and b[4] == 1 and b[5] == 1  # ELF32, little endian
    shoff, = struct.unpack_from("<I", b, 0x20)
    shentsize, shnum, shstrndx = struct.unpack_from("<HHH", b, 0x2E)
    hdrs = [struct.unpack_from("<10I", b, shoff + i * shentsize) for i in range(shnum)]
    name = lambda off, tab: b[tab[4] + off:b.index(b"\0", tab[4] + off)].decode()
    sizes = {"text": 0, "rodata": 0, "data": 0, "bss": 0}
    symbols = {}
    for h in hdrs:
        sh_type, flags, size = h[1], h[2], h[5]
        if sh_type == 2:  # SHT_SYMTAB: st_name, st_value, st_size, info, other, shndx
            link = hdrs[h[6]]
            for off in range(h[4], h[4] + size, 16):
                st_name, _, st_size = struct.unpack_from("<III", b, off)
                if st_name:
                    symbols[name(st_name, link)] = st_size
        if not flags & 0x2:  # SHF_ALLOC
            continue
        kind = ("text" if flags & 0x4 else "rodata" if not flags & 0x1
                else "bss" if sh_type == 8 else "data")
        sizes[kind] += size
    return sizes, symbols


@pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None, reason="no arm-none-eabi-gcc")
def test_the_footprint_table_is_the_objects_sections(ur5_report, tmp_path):
    """The footprint section's numbers against the objects themselves: the same generated C
    compiled here with the flags the report names, every object's allocated bytes read from
    its ELF section headers, the work struct's size from a probe's symbol table."""
    import subprocess

    import mac

    r, page = ur5_report
    text = r.path.read_text()
    flags = re.search(r"arm-none-eabi-gcc ([^:<]*): the controller", text).group(1).split()
    system = mac.load_system(UR5)
    mac.compile(system, tmp_path / "ur5", log=lambda m: None, build=False)
    name, cdir = system.name, tmp_path / "ur5" / "c"
    mine = {}
    for src in sorted(cdir.glob("*.c")):
        obj = tmp_path / (src.stem + ".o")
        subprocess.run(["arm-none-eabi-gcc", *flags, "-c", str(src), "-o", str(obj)], cwd=cdir, check=True)
        mine[src.stem] = _elf32_sizes(obj)[0]
    probe = tmp_path / "probe.c"
    probe.write_text(f'#include "{name}.h"\nchar probe_work[sizeof({name}_work)];\n')
    subprocess.run(["arm-none-eabi-gcc", *flags, "-I", str(cdir), "-c", str(probe), "-o", str(tmp_path / "probe.o")],
                   check=True)
    work = _elf32_sizes(tmp_path / "probe.o")[1]["probe_work"]
    (table,) = page.tables["footprint"]
    rows = {row[0]: [int(c) for c in row[1:]] for row in table[1:]}
    assert rows == {k: [v["text"], v["rodata"], v["data"], v["bss"]] for k, v in mine.items()}
    ctrl = [mine[f"{name}_control"], mine[f"{name}_runtime"]]
    flash = sum(o["text"] + o["rodata"] for o in ctrl)
    ram = sum(o["data"] + o["bss"] for o in ctrl) + work
    assert work > 0 and flash > 1000
    got = dict(re.findall(r"<dt>([^<]*)</dt><dd>([^<]*)</dd>", text.split("<h2 id='footprint'>")[-1]))
    assert got["controller flash"] == f"{flash} B ({flash / 1024:.1f} KiB)", (got, flash)
    assert got["controller RAM"] == f"{ram} B ({ram / 1024:.2f} KiB)", (got, ram)


def test_images_are_embedded_pngs_and_nothing_is_external(ur5_report):
    r, page = ur5_report
    assert len(page.imgs) == r.figures >= (2 if HAS_CAMPAIGN else 1)
    check_images(page)
    check_offline(page, r.path)


def test_verify_table_equals_mac_verify(ur5_report):
    """The model check's table against its numbers recomputed here: mac's model (the
    quantities the controller is generated from) against Pinocchio called directly (crba,
    nonLinearEffects, computeGeneralizedGravity; the frame pose, Jacobian and classical
    acceleration and the Euler-rate output through mac.harness.reference), at the report's
    random states (mac verify's sampler, seed 0): largest absolute and relative errors."""
    import pinocchio as pin

    import mac
    from mac.harness.reference import PinocchioSystem
    from mac.harness.verify import random_states
    from mac.model import output_layout

    _, page = ur5_report
    system = mac.load_system(UR5)
    model = mac.build_model(system)
    ref = PinocchioSystem(system)
    (arm,) = ref.arms
    pm, pd = arm.model, arm.data
    ang = output_layout(system)[0]
    errs: dict[str, tuple[float, float]] = {}
    scaled: dict[str, float] = {}

    def add(name, mine, want, angles=None, power=0):
        d = np.asarray(mine, float) - np.asarray(want, float)
        if angles is not None:
            d[angles] = (d[angles] + np.pi) % (2 * np.pi) - np.pi
        a = float(np.abs(d).max())
        r = a / max(float(np.abs(want).max()), 1e-12)
        old = errs.get(name, (0.0, 0.0))
        errs[name] = (max(old[0], a), max(old[1], r))
        # the Euler-rate map B^-1 amplifies round-off by 1 / cos(pitch) per use (the output's
        # Jacobian once, its drift B^-1 (w' - B' B^-1 w) twice)
        scaled[name] = max(scaled.get(name, 0.0), r * cos_pitch ** power)

    for q, qd in random_states(system, STATES, 0):
        pq = arm.pin_q(q)
        cos_pitch = float(np.sqrt(1 - arm.tip_pose(q)[2, 0] ** 2))  # R = Rz Ry Rx: R[2, 0] = -sin(pitch)
        M = pin.crba(pm, pd, pq)
        add("mass_matrix", model.mass_matrix(q), np.triu(M) + np.triu(M, 1).T)
        add("bias", model.bias(q, qd), pin.nonLinearEffects(pm, pd, pq, qd))
        add("gravity", model.gravity(q), pin.computeGeneralizedGravity(pm, pd, pq))
        add("output", model.output(q), arm.output(q, system.task.orientation), angles=ang)
        Jy, dJy = arm.output_jacobian_and_drift(q, qd, system.task.orientation)
        add("output_jacobian", model.output_jacobian(q), Jy, power=1)
        add("output_drift", model.output_drift(q, qd), dJy, power=2)
        add("tip_pose", model.tip_pose(q), arm.tip_pose(q))
        J, dJ = model.jacobian(q, qd)
        Jr, dJr = arm.jacobian(q, qd)
        add("jacobian", J, Jr)
        add("jacobian_drift", dJ, dJr)
    (table,) = page.tables["verify"]
    shown = {row[0]: (float(row[1]), float(row[2])) for row in table[1:]}
    assert set(shown) == set(errs), (set(shown), set(errs))
    for name, (a, r) in errs.items():
        # the table prints 4 significant digits (%.3e): equal to half a unit of the last one
        assert shown[name][0] == pytest.approx(a, rel=5e-4, abs=1e-300), (name, shown[name], a)
        assert shown[name][1] == pytest.approx(r, rel=5e-4, abs=1e-300), (name, shown[name], r)
        # round-off: mac's recursions and Pinocchio's differ by a few ulp per joint of the
        # chain's 6 (eps = 2.2e-16 relative each), times the Euler map's 1 / cos(pitch)^power:
        # below 64 eps; measured at most 8.9 eps (output_drift; 2.7 its Jacobian, 3.6 the rest)
        assert scaled[name] < 64 * np.finfo(float).eps, (name, scaled[name])
    assert all(row[3] == "ok" for row in table[1:])


@pytest.mark.skipif(not HAS_CAMPAIGN, reason="mac.campaign is not importable")
def test_campaign_section_has_histograms_and_percentiles(ur5_report):
    _, page = ur5_report
    tables = page.tables["campaign"]
    pct = tables[0]
    assert pct[0][0] == "quantity" and "with LQ p50" in pct[0] and "without LQ max" in pct[0]
    labels = [row[0] for row in pct[1:]]
    assert "max position error (mm)" in labels and "peak |torque| (N m)" in labels
    assert all(re.match(r"^[-+\d.e]+$|^-$", c) for row in pct[1:] for c in row[1:])


def test_campaign_json_and_how_to(tmp_path):
    """A saved campaign is drawn from its JSON alone; without one the section says how."""
    runs = [{"index": i, "metrics": {c: {"position": 1e-3 * (i + 1) * f, "orientation": None,
                                         "velocity": 2e-3 * (i + 1), "torque": 10.0 + i,
                                         "status": 0, "error": None}
                                     for c, f in (("lq", 1.0), ("nolq", 3.0))}} for i in range(20)]
    pct = {c: {"position": {"50": 0.01, "90": 0.02, "99": 0.03, "100": 0.04}, "orientation": None,
               "velocity": {"50": 0.1, "90": 0.2, "99": 0.3, "100": 0.4},
               "torque": {"50": 10.0, "90": 20.0, "99": 25.0, "100": 29.0}} for c in ("lq", "nolq")}
    data = {"system": "ur5", "samples": 20, "param_error": 0.3, "seed": 7, "distribution": "uniform",
            "duration": 2.0, "rate": 1000.0, "percentiles": pct,
            "worst": [{"metric": "position", "controller": "nolq", "index": 19, "value": 0.06}], "runs": runs}
    saved = tmp_path / "campaign.json"
    saved.write_text(json.dumps(data))
    out = tmp_path / "c.html"
    r = build_report(UR5, out, sections=["campaign"], campaign_json=saved)
    page = parse(out)
    assert [i for i, _ in page.h2] == ["campaign"]
    check_images(page)
    check_offline(page, out)
    pct_table, worst = page.tables["campaign"]
    assert pct_table[1] == ["max position error (mm)", "10", "20", "30", "40", "10", "20", "30", "40"]
    assert [row[0] for row in pct_table[1:]] == ["max position error (mm)", "max velocity error (mm/s)",
                                                  "peak |torque| (N m)"]  # no orientation: all None
    assert worst[1] == ["position", "without LQ", "19", "60 mm"]
    assert "--rerun INDEX --param-error 0.3 --seed 7" in out.read_text()
    assert r.figures == 1 and "compile" not in r.timings  # the campaign alone compiles nothing
    build_report(UR5, out, sections=["campaign"])
    assert "No campaign in this report. Add it with mac report SYSTEM --campaign N" in out.read_text()


def _one_line_error(capsys, argv, key):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("mac: error: ") and "\n" not in err and key in err, err
    return err


def test_bad_input_exits_2_without_a_file(tmp_path, capsys):
    out = tmp_path / "r.html"
    _one_line_error(capsys, ["report", UR5, "-o", str(tmp_path / "r.txt")], "-o")
    _one_line_error(capsys, ["report", UR5, "-o", str(tmp_path / "nowhere" / "r.html")], "-o")
    _one_line_error(capsys, ["report", str(tmp_path / "missing.yaml"), "-o", str(out)], "missing.yaml")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    _one_line_error(capsys, ["report", UR5, "-o", str(out), "--campaign-json", str(bad)], "--campaign-json")
    bad.write_text("[1, 2]")
    _one_line_error(capsys, ["report", UR5, "-o", str(out), "--campaign-json", str(bad)], "--campaign-json")
    _one_line_error(capsys, ["report", UR5, "-o", str(out), "--sections", "system,plots"], "--sections")
    _one_line_error(capsys, ["report", UR5, "-o", str(out), "--duration", "-1"], "--duration")
    _one_line_error(capsys, ["report", UR5, "-o", str(out), "--campaign", "0"], "--campaign")
    _one_line_error(capsys, ["report", UR5, "-o", str(out), "--param-error", "1.5", "--campaign", "2"],
                    "--param-error")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.json"]


def test_failure_mid_report_keeps_the_old_file(tmp_path, monkeypatch):
    """A section that raises leaves the previous report as it was and no temporary file."""
    import mac.report as report

    out = tmp_path / "r.html"
    out.write_text("previous report")

    def boom(ctx):
        raise RuntimeError("boom")

    monkeypatch.setitem(report._SECTION_FUNCS, "bench", boom)
    with pytest.raises(RuntimeError, match="boom"):
        build_report(UR5, out, sections=["campaign", "bench"])
    assert out.read_text() == "previous report"
    assert [p.name for p in tmp_path.iterdir()] == ["r.html"]


def test_cli_writes_the_report(tmp_path, capsys):
    out = tmp_path / "r.html"
    assert main(["report", UR5, "-o", str(out), "--sections", "campaign,bench", "--no-bench"]) == 0
    text = capsys.readouterr().out
    assert f"wrote {out}" in text
    page = parse(out)
    assert [i for i, _ in page.h2] == ["campaign", "bench"]
    check_offline(page, out)


@pytest.mark.slow
@pytest.mark.parametrize("example, panel", [("puma560_voltage.yaml", "motor current (A)"),
                                            ("ur5_flexible.yaml", "spring deflection"),
                                            ("two_ur5.yaml", "joint torque")])
def test_laws_beyond_the_rigid_arm(tmp_path, example, panel):
    """Voltage and flexible-joint laws and a closed chain: their plots carry the currents, the
    spring deflections, the torques of both arms; the relative degrees are the law's."""
    out = tmp_path / "r.html"
    r = build_report(EXAMPLES / example, out, states=20, duration=0.2, bench=False,
                     sections=["system", "verify", "simulate", "footprint"])
    page = parse(out)
    assert [i for i, _ in page.h2] == ["system", "verify", "simulate", "footprint"]
    check_images(page)
    check_offline(page, out)
    html = out.read_text()
    assert panel in html and r.ok
    r_expected = {"puma560_voltage.yaml": "3", "ur5_flexible.yaml": "4", "two_ur5.yaml": "2"}[example]
    assert {row[1] for row in page.tables["system"][-2][1:]} == {r_expected}


@pytest.mark.slow
def test_paper_table_beside_mac(tmp_path):
    """The paper's PUMA 560: Table 1 of 001 beside mac's 18 runs, with its figure; and the bench."""
    out = tmp_path / "r.html"
    r = build_report(EXAMPLES / "puma560_table1.yaml", out, states=20, iterations=20000,
                     sections=["paper", "bench"])
    page = parse(out)
    (table,) = page.tables["paper"]
    assert len(table) == 1 + 9
    # error | per cell: mac, paper, mac / paper
    assert table[1][0] == "+0% (+0%)" and table[1][2] == "0.008" and table[1][5] == "0.027"
    # the plant's +5 % run beside the paper's -5 % column (mac.harness.paper.PLUS_P = -1)
    assert table[2][0] == "+5% (-5%)" and table[2][8] == "0.099"
    assert float(table[1][3]) == pytest.approx(float(table[1][1]) / 0.008, abs=0.006)
    ratios = np.array([[float(v) for v in row[3::3]] for row in table[1:]])
    # as tests/test_paper.py's bands: the 0 % column within ZERO_BAND 1.7, the others within 1.5
    assert np.all((ratios[0] < 1.7) & (ratios[0] > 1 / 1.7)), ratios
    assert np.all((ratios[1:] < 1.5) & (ratios[1:] > 1 / 1.5)), ratios
    assert "each of the nonzero columns within a factor 1.13" in out.read_text()
    check_images(page)
    assert "us (median of batches" in out.read_text()
    assert r.ok


@pytest.mark.slow
def test_paper_table2_beside_mac(tmp_path):
    """The paper's two PUMA 560 (examples/two_puma560_table2.yaml): Table 2 of 001 beside mac's
    10 runs, the paper's printed numbers in their cells, with its figure."""
    from mac.harness.paper import TABLE2

    out = tmp_path / "r.html"
    r = build_report(EXAMPLES / "two_puma560_table2.yaml", out, sections=["paper"])
    page = parse(out)
    (table,) = page.tables["paper"]
    assert len(table) == 1 + 5
    # leader / follower (the plant's errors) | the paper's column, PLUS_P = -1 x them | per cell
    # (coordinated / none position, velocity): mac, paper, mac / paper
    assert table[1][:2] == ["+0% / +0%", "+0% / +0%"] and table[3][:2] == ["+10% / -10%", "-10% / +10%"]
    for row, pair in zip(table[1:], TABLE2["errors"]):
        paper = [TABLE2[k][TABLE2["errors"].index(pair)] for k in ("position_with_mm", "position_without_mm",
                                                                   "velocity_with_mm_s", "velocity_without_mm_s")]
        assert [float(v) for v in row[3::3]] == pytest.approx(paper)
        # the ratio column is mac / paper of its row, to the printed 3 digits
        for mac_v, p, ratio in zip(row[2::3], row[3::3], row[4::3]):
            assert float(ratio) == pytest.approx(float(mac_v) / float(p), rel=0.01, abs=0.006)
    html = out.read_text()
    assert "Table 2 of paper 001" in html and "follower: plan" in html
    check_images(page)
    assert r.ok
