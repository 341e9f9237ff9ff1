"""`mac simulate` as a control engineer reads it: a conditioned default start when the file
has no simulate: block, damped or held ticks reported in words and failing the run, units
and significant digits, the paper's columns only for the paper's arm, a plot with one panel
per quantity kind, and output folders under mac-out/."""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pytest

import mac
from mac.cli import _outdir, main
from mac.harness.paper import is_paper_system
from mac.harness.simulate import (DEFAULT_CONDITIONING, ClosedChainPlant, choose_default, conditioning,
                                  default_simulation, plot, run_scenario, status_summary)
from mac.harness.plots import panels

from conftest import EXAMPLES
from ref_zoh import closed_chain_states, internal_bounds

URDF = "package://example-robot-data/robots"
ARM = """name: {name}
gravity: [0, 0, -9.81]
arms:
  - name: arm
    {arm}
task:
  orientation: zyx
controller:
  formulation: task_space
  poles: {{zeta: 1.0, omega_n: 10.0}}
"""
UR10 = ARM.format(name="ur10", arm=f"urdf: {URDF}/ur_description/urdf/ur10_robot.urdf\n    tip: tool0")
KINOVA = ARM.format(name="kinova", arm=f"urdf: {URDF}/kinova_description/robots/kinova.urdf\n"
                                       "    tip: j2s6s200_end_effector")
# the UR5 stretched out at q = 0 (wrist singular), moved 5 cm: every tick is damped
UR5_SINGULAR = (EXAMPLES / "ur5.yaml").read_text().replace("name: ur5", "name: ur5s") + """
simulate:
  q0: [0, 0, 0, 0, 0, 0]
  duration: 0.2
  move: [0.05, 0, 0, 0, 0, 0]
  move_time: [0, 0.2]
"""


def _file(tmp_path: Path, text: str, name: str = "system.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _without_simulate(source: Path | str) -> str:
    """The system file's text (a path or the text itself) without its simulate: block."""
    text = source.read_text() if isinstance(source, Path) else source
    return text[:text.index("\nsimulate:")] + "\n" if "\nsimulate:" in text else text


def _sigma_ratio(J: np.ndarray) -> float:
    s = np.linalg.svd(J, compute_uv=False)
    return s[-1] / s[0]


@pytest.mark.parametrize("text", [UR10, KINOVA, (EXAMPLES / "ur5.yaml").read_text()],
                         ids=["ur10", "kinova", "ur5"])
def test_default_start_is_conditioned_where_zero_is_singular(tmp_path, text):
    system = mac.load_system(_file(tmp_path, text))
    assert system.simulation is None
    model = mac.build_model(system)
    # the old default, q0 = 0 and no move, is singular for all three (UR: 1e-28 .. 1e-17)
    assert _sigma_ratio(model.output_jacobian(np.zeros(system.nq))) < 1e-12
    choice = choose_default(system, model)
    sim = choice.simulation
    ratio = _sigma_ratio(model.output_jacobian(sim.q0))  # numpy's SVD, independently
    # a backward-stable SVD has sigma_min to n eps sigma_max (n = 6): n eps / ratio relative
    # (4e-14 .. 6.6e-14 here; measured 0, the same LAPACK on the same matrix); abs=0, or
    # approx's default abs = 1e-12 would rule (1e-12 / ratio, 2e-11 .. 5e-11 relative)
    rel = 6 * np.finfo(float).eps / ratio
    assert ratio == pytest.approx(choice.conditioning, rel=rel, abs=0)
    assert ratio > DEFAULT_CONDITIONING  # measured 0.0327 (UR10), 0.0201 (Kinova), 0.0519 (UR5)
    assert conditioning(system, model, sim.q0) == pytest.approx(ratio, rel=rel, abs=0)
    np.testing.assert_array_equal(sim.move, [0.05, 0, 0, 0.1, 0, 0])  # m, m, m, rad, rad, rad
    assert sim.move_time == (0.0, 1.0) and sim.duration == 2.0 and sim.rate == 1000.0
    assert np.array_equal(default_simulation(system, model).q0, sim.q0)  # deterministic
    for jt, q in zip(system.arms[0].joints, sim.q0):  # inside the limits
        assert jt.qlim is None or jt.qlim[0] <= q <= jt.qlim[1]


def test_closed_chain_default_closes_the_chain(tmp_path):
    system = mac.load_system(_file(tmp_path, _without_simulate(EXAMPLES / "two_puma560.yaml")))
    model = mac.build_model(system)
    choice = choose_default(system, model)
    sim = choice.simulation
    assert choice.conditioning > DEFAULT_CONDITIONING  # measured 0.0186
    # the start is a closed chain at the object pose, to mac.closure's tolerance tol = 1e-12 on
    # each tip's translation and rotation vector: y(q0) read through arm 0, its ZYX angles off
    # by at most tol (1 + 2 / cos(pitch)) (the angle rates' map; measured 0) ...
    tol = 1e-12
    pitch = sim.object_pose[4]
    np.testing.assert_allclose(model.output(sim.q0), sim.object_pose, atol=tol * (1 + 2 / abs(np.cos(pitch))))
    # ... and arm 1's tip at its grasp: both tips' residuals, the rotation's carried over the
    # grasps' levers (|p| <= 1 m): 4 tol (measured 4.4e-16)
    T = model.tip_pose(sim.q0, "right")
    T_o = model.tip_pose(sim.q0, "left") @ np.linalg.inv(system.object.grasps["left"])
    assert max(np.linalg.norm(g[:3, 3]) for g in system.object.grasps.values()) <= 1.0
    np.testing.assert_allclose(T, T_o @ system.object.grasps["right"], atol=4 * tol)
    for a in system.arms:  # every arm's own Jacobian conditioned, not only arm 0's
        assert _sigma_ratio(model.jacobian(sim.q0, np.zeros(12), a.name)[0]) > DEFAULT_CONDITIONING


def test_closed_chain_without_a_default_is_refused(tmp_path, capsys):
    # bases 6 m apart: no object pose is in reach of both arms
    text = _without_simulate(EXAMPLES / "two_puma560.yaml").replace("[0, 0.55, 0]", "[0, 3, 0]") \
        .replace("[0, -0.55, 0]", "[0, -3, 0]")
    path = _file(tmp_path, text)
    rc = main(["simulate", str(path), "-o", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith(f"mac: error: {path}: simulate: no simulate: block, and none of ")
    assert "add a simulate: block with q0 and object_pose" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "out").exists()  # refused before anything was compiled


def test_default_run_reports_units_folder_and_plot(tmp_path, capsys):
    out, png = tmp_path / "out", tmp_path / "run.png"
    rc = main(["simulate", str(EXAMPLES / "ur5.yaml"), "-o", str(out), "--plot", str(png)])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert ("no simulate: block: start q0 = [1, -1, 1, -1, 1, -1] rad (mid-range with +-1 rad "
            "offsets; sigma_min/sigma_max of dy/dq 0.0519); quintic move +5 cm x, +0.1 rad yaw "
            "over 1 s, 2 s at 1000 Hz") in text
    assert f"controller in {out} (C in {out}/c, library in {out}/lib)" in text
    assert (out / "c" / "ur5.h").is_file()
    pos = float(text.split("max position error ")[1].split(" mm,")[0])
    assert 1e-4 < pos < 0.01, pos  # mm; measured 0.00242: the arm moved (not "0.0000 mm")
    assert " mm/s, final position error " in text and " mrad, max ZYX angle rate error " in text
    assert " mrad/s\n" in text and "N m (shoulder_lift_joint, t = " in text
    assert "status: 0 on all 2001 ticks" in text
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f"wrote {png} (7 panels: " in text


def test_damped_ticks_fail_the_run_unless_allowed(tmp_path, capsys):
    path = _file(tmp_path, UR5_SINGULAR)
    rc = main(["simulate", str(path), "-o", str(tmp_path / "a")])
    cap = capsys.readouterr()
    assert rc == 1
    assert ("status: the controller damped 201 of 201 ticks near a singularity (SINGULAR); held "
            "the torque on 0 ticks (HELD); clipped a torque to its limit on 0 ticks (SATURATED)") in cap.out
    assert "--allow-singular" in cap.err
    assert main(["simulate", str(path), "-o", str(tmp_path / "b"), "--allow-singular"]) == 0


def test_status_summary_words_and_verdict():
    text, bad = status_summary(np.array([0, 1, 1, 4, 16 | 2, 0]))
    assert bad and text.startswith("the controller damped 2 of 6 ticks near a singularity (SINGULAR); "
                                   "held the torque on 1 ticks (HELD); read a non-finite input on 1 ticks")
    assert "clipped a torque to its limit on 1 ticks (SATURATED); first at tick 1" in text
    text, bad = status_summary(np.array([0, 4, 4]))  # saturation alone is reported, not a failure
    assert not bad and "clipped a torque to its limit on 2 ticks (SATURATED)" in text
    assert status_summary(np.zeros(3, int)) == (
        "0 on all 3 ticks (the exact linearizing law: no damping, no hold, no clipping)", False)


def test_every_law_names_itself_in_the_status_line():
    """The status line's words are the law's own (Law.status_words): 004's passivity-based law
    and the sliding-mode laws are not called exact linearizing laws."""
    from mac.laws import REGISTRY

    words = {law.name: law.status_words for law in REGISTRY}
    assert words["flexible_passivity"] == "004's passivity-based law"
    assert words["variable_structure"] == words["adaptive_sliding_mode"] == "the sliding-mode law"
    assert all(w == "the exact linearizing law" for n, w in words.items()
               if n not in ("flexible_passivity", "variable_structure", "adaptive_sliding_mode"))


def test_the_table_runs_status_line_names_the_law(tmp_path, capsys):
    """mac simulate --table on 004's law (its two-arm chain, two runs of 2 ms): the status line
    over the runs names 004's passivity-based law, as the single run's does."""
    import yaml

    doc = yaml.safe_load((EXAMPLES / "two_planar3_flexible_passivity.yaml").read_text())
    doc["simulate"].update(duration=0.002, table=[0.0])
    path = tmp_path / "fp.yaml"
    path.write_text(yaml.safe_dump(doc))
    assert main(["simulate", str(path), "--table", "--python-loop", "-o", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if x.startswith("status over the 2 runs: "))
    assert line.startswith("status over the 2 runs: 0 on all ") and line.endswith(
        " ticks (004's passivity-based law: no damping, no hold, no clipping)"), line


def test_plot_panels_names_and_status_spans(tmp_path):
    system = mac.load_system(_file(tmp_path, UR5_SINGULAR))
    ctrl = mac.compile(system, tmp_path / "out", log=lambda m: None)
    r = run_scenario(ctrl, system)
    fig = plot(r, tmp_path / "p.png", title="singular")
    axes = panels(fig)  # (the figure's last axes is the key of the shaded spans)
    assert [a.get_ylabel() for a in axes] == [
        "position y, y_d (m)", "position error (mm)", "position rate error (mm/s)",
        "angles y, y_d (rad)", "angle error (mrad)", "angle rate error (mrad/s)", "joint torque (N m)"]
    labels = [t.get_text() for t in axes[0].get_legend().get_texts()]
    assert labels == ["x", "y", "z", "x ref", "y ref", "z ref"]
    assert [t.get_text() for t in axes[4].get_legend().get_texts()] == ["yaw", "pitch", "roll"]
    assert "elbow_joint" in [t.get_text() for t in axes[6].get_legend().get_texts()]
    # every tick SINGULAR: one shaded span over the run in every panel, and its key
    for ax in axes:
        assert len(ax.patches) == 1 and ax.patches[0].get_gid() == "status"
        x0, x1 = ax.patches[0].get_x(), ax.patches[0].get_x() + ax.patches[0].get_width()
        assert x0 == 0.0 and x1 == pytest.approx(0.201)
    key = [a for a in fig.axes if a not in axes]
    assert "status SINGULAR (damped)" in [t.get_text() for t in key[0].get_legend().get_texts()]
    assert (tmp_path / "p.png").stat().st_size > 10_000
    # the y panel's angles are continuous (y_d + the wrapped error), not atan2's +-pi jumps
    yaw = axes[3].get_lines()[0].get_ydata()
    assert np.abs(np.diff(yaw)).max() < 0.01


def test_closed_chain_report_per_arm(tmp_path, capsys):
    text = (EXAMPLES / "two_puma560.yaml").read_text().replace("duration: 2.0", "duration: 0.2") \
        .replace("move_time: [0.0, 1.5]", "move_time: [0.0, 0.2]")
    path = _file(tmp_path, text)
    rc = main(["simulate", str(path), "-o", str(tmp_path / "out"), "--plot", str(tmp_path / "cc.png")])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "closed chain: max constraint drift " in out and " m; internal wrench at the end" in out
    # the internal wrench at the end is the last record's, whose torque is the last tick's,
    # held (tests/ref_zoh.py's internal_bounds, from the same run on the Python loop: the
    # closure's |lambda| d / lever + 2 |S dtau|, the move ending with the run, where the
    # quintic's jerk peaks): bound 2.9e-5 N (the closure's 9.5e-6 at the fast move's drift,
    # 2.9e-8 m, + 2 |S dtau| = 2 x 9.9e-6), measured 4.93e-6 N, the Python loop's 4.93e-6 too;
    # printed to 3 digits (half a unit of the third: 0.5 %)
    system = mac.load_system(path)
    with closed_chain_states() as states:
        r = run_scenario(mac.load(tmp_path / "out"), system)
    _, last = internal_bounds(system, ClosedChainPlant(system), states, r.drift.max())
    for arm in ("left: ", "right:"):
        line = next(l for l in out.splitlines() if l.strip().startswith(arm))
        assert " N, m = [" in line and " N m" in line and "commanded, object frame" in line
        f = np.array(line.split("f = [")[1].split("]")[0].split(", "), float)
        assert np.abs(f).max() < 1.005 * last, (f, last)  # N; commanded 0
    assert ("(10 panels: object position y, y_d (m), object position error (mm), object position rate error "
            "(mm/s), object angles y, y_d (rad), ") in out
    assert "internal force (N), internal moment (N m), left joint torque (N m), right joint torque (N m))" in out


def test_table_has_paper_columns_only_for_the_paper_system(tmp_path, capsys):
    short = "simulate:\n  q0: [0, 45*deg, 180*deg]\n  duration: 0.2\n  table: [0, 0.1]\n"
    puma = _without_simulate(EXAMPLES / "puma560_table1.yaml") + short
    other = (EXAMPLES / "puma560.yaml").read_text().replace("dh: puma560", "dh: puma560_akb")
    other = _without_simulate(other) + short.replace("180*deg]", "180*deg, 0, 45*deg, 90*deg]")
    assert main(["simulate", str(_file(tmp_path, puma, "p.yaml")), "--table", "-o", str(tmp_path / "p")]) == 0
    out = capsys.readouterr().out
    assert "paper = Table 1 of paper 001" in out and "no paper numbers" not in out
    assert f"controllers in {tmp_path / 'p'} (with LQ) and {tmp_path / 'p_nolq'} (without)" in out
    assert (tmp_path / "p_nolq" / "c").is_dir()
    row = next(l for l in out.splitlines() if l.startswith("   +10%"))
    # the plant's +10 % beside the paper's -10 % column (mac.harness.paper.PLUS_P = -1), whose
    # position error with LQ is 0.46 mm
    assert row.split()[1:3] == ["-10%", "|"] and row.split()[4] == "0.46"
    mac_mm, paper_mm, ratio = (float(v) for v in row.split()[3:6])
    # the ratio of the unrounded numbers to two decimals (0.005), mac's to three significant
    # digits (half a unit of its third, over the paper's): 0.0061 here
    half = 0.5 * 10.0 ** (np.floor(np.log10(mac_mm)) - 2)
    assert ratio == pytest.approx(mac_mm / paper_mm, abs=0.005 + half / paper_mm + 1e-12)
    assert main(["simulate", str(_file(tmp_path, other, "o.yaml")), "--table", "-o", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out
    assert "no paper numbers for this system" in out and "paper =" not in out
    assert "angle (mrad)" in out and "status over the 4 runs: 0 on all 804 ticks" in out


def test_paper_system_test():
    assert is_paper_system(mac.load_system(EXAMPLES / "puma560_table1.yaml"))
    assert is_paper_system(mac.load_system(EXAMPLES / "puma560.yaml"))
    for f in ("ur5.yaml", "two_puma560.yaml", "panda.yaml"):
        assert not is_paper_system(mac.load_system(EXAMPLES / f)), f


def test_output_folders_are_under_mac_out(tmp_path, monkeypatch, capsys):
    system = mac.load_system(EXAMPLES / "ur5.yaml")
    ns = lambda o: argparse.Namespace(outdir=o)
    assert _outdir(ns(None), system) == Path("mac-out/ur5")
    assert _outdir(ns(None), system, "_nolq") == Path("mac-out/ur5_nolq")
    assert _outdir(ns("x/y/"), system, "_nolq") == Path("x/y_nolq")
    assert _outdir(ns("."), system, "_nolq") == Path.cwd().with_name(Path.cwd().name + "_nolq")
    monkeypatch.chdir(tmp_path)
    assert main(["compile", str(EXAMPLES / "ur5.yaml")]) == 0
    assert (tmp_path / "mac-out" / "ur5" / "c" / "ur5.h").is_file() and not (tmp_path / "build").exists()
    assert "wrote mac-out/ur5/c (" in capsys.readouterr().out
