"""The figures of ``mac simulate --plot`` and ``mac report`` (issue 23): one layout per law
family, each read off a real short closed-loop run of an example (the Python loop).

For every family the panels' y labels name the law's own quantities with their units (force
and its reference for hybrid laws, the relative error and its rate for leader/follower, f_n,
f_nd and s for 002, the estimates beside the plant's values for 003, spring deflections in
mrad / mm, currents and voltages, the object's pose and internal wrench), the plotted lines
are the SimResult's records, every panel with more than one line has a legend, the window is
a span in every panel when set, a panel clipped past its start transient says so, and the
title does not overlap a panel.
"""
from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

import mac
from mac.harness.plots import CLIP_NOTE, SurfaceInfo, coordinate_unit, panels, plot, surface_figure
from mac.harness.simulate import default_simulation, run_scenario

from conftest import EXAMPLES, ROOT


def _short(system, duration: float, **changes):
    """`system` with its simulate: block (or the default run) cut to `duration` s (the move
    as it was, unless `changes` say otherwise: the run sees its start)."""
    sim = system.simulation
    if sim is None:
        from mac.model import build_model

        sim = default_simulation(system, build_model(system))
    sim = dataclasses.replace(sim, duration=duration, **changes)
    return dataclasses.replace(system, simulation=sim)


_RUNS: dict = {}


def _run(example_controller, name: str, duration: float, **changes):
    """(system, result) of examples/<name>.yaml's controller on its shortened run (cached per
    process: several tests read one run)."""
    key = (name, duration, tuple(sorted(changes.items())))
    if key not in _RUNS:
        system = _short(mac.load_system(EXAMPLES / f"{name}.yaml"), duration, **changes)
        _RUNS[key] = system, run_scenario(example_controller(name), system, fast=False)
    return _RUNS[key]


def _panel(fig, label: str):
    """The panel whose y label is `label` (exactly one)."""
    found = [ax for ax in panels(fig) if ax.get_ylabel() == label]
    assert len(found) == 1, (label, [ax.get_ylabel() for ax in panels(fig)])
    return found[0]


def _lines(ax) -> dict:
    return {ln.get_label(): np.asarray(ln.get_ydata(), float) for ln in ax.get_lines()}


def _extent(patch) -> tuple[float, float]:
    """(t0, t1) of an axvspan (a Rectangle in data x)."""
    return float(patch.get_x()), float(patch.get_x() + patch.get_width())


def _windows(ax) -> list[tuple[float, float]]:
    return [_extent(p) for p in ax.patches if p.get_gid() == "window"]


def _check_rules(fig, result, title: str) -> None:
    """What every figure must do: units in every y label, a legend naming every line where a
    panel has more than one, the window in every panel when set, no overlapping title."""
    axes = panels(fig)
    assert axes
    for ax in axes:
        label = ax.get_ylabel()
        assert label.endswith(")") and " (" in label, label  # "quantity (unit)"
        lines = ax.get_lines()
        assert lines, label
        for ln in lines:
            assert len(ln.get_xdata()) == len(result.t) and np.array_equal(ln.get_xdata(), result.t), label
        if len(lines) > 1:
            legend = ax.get_legend()
            assert legend is not None, label
            assert [t.get_text() for t in legend.get_texts()] == [ln.get_label() for ln in lines], label
        spans = _windows(ax)
        if result.window is None:
            assert not spans, label
        else:
            assert spans == [pytest.approx(tuple(result.window))], (label, spans)
    if result.window is not None:
        key = [ax for ax in fig.axes if ax.get_label() == "key"]
        assert len(key) == 1
        text = [t.get_text() for t in key[0].get_legend().get_texts()]
        assert any(t.startswith(f"simulate.window {result.window[0]:g}-{result.window[1]:g} s") for t in text), text
    # the title is the suptitle, laid out by the constrained layout: above every panel
    assert fig._suptitle is not None and fig._suptitle.get_text() == title
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    top = fig._suptitle.get_window_extent(renderer)
    for ax in fig.axes:
        box = ax.get_tightbbox(renderer)
        assert not top.overlaps(box), (ax.get_ylabel(), top, box)


def _clipped(ax) -> str:
    return ax.get_title(loc="right")


# ----------------------------------------------------------------------------- families

def test_task_space_table1_marks_its_window_and_clips_the_start(example_controller):
    """The Table 1 PUMA (3 joints, positions only): the window is a span in every panel, the
    error panels are clipped from the window's start (the 1 cm start offset is off-scale) and
    say so; the error line is the SimResult's e in mm."""
    system, r = _run(example_controller, "puma560_table1", 1.0, window=(0.5, 1.0), move_time=(0.5, 1.0))
    title = "table 1, shortened"
    fig = plot(r, None, title=title)
    assert [ax.get_ylabel() for ax in panels(fig)] == [
        "position y, y_d (m)", "position error (mm)", "position rate error (mm/s)", "joint torque (N m)"]
    _check_rules(fig, r, title)
    ax = _panel(fig, "position error (mm)")
    lines = _lines(ax)
    assert list(lines) == ["x", "y", "z"]
    for j, n in enumerate("xyz"):
        assert np.array_equal(lines[n], 1e3 * r.e[:, j])
    assert _clipped(ax) == CLIP_NOTE.format(0.5) == "y clipped to t >= 0.5 s; start transient off-scale"
    lo, hi = ax.get_ylim()
    late = 1e3 * r.e[r.t >= 0.5]
    assert lo <= late.min() and late.max() <= hi  # the window's errors all in view
    assert np.abs(1e3 * r.e).max() > 5 * max(abs(lo), abs(hi))  # the start transient is not
    # the reference panel is not clipped: it shows the whole run
    assert _clipped(_panel(fig, "position y, y_d (m)")) == ""


def test_hybrid_draws_the_force_and_its_reference(example_controller):
    """ur5_hybrid (x, y, fz, yaw, pitch, roll): a force column with f and f_d (N), the force
    error and its rate, the recorded force rows; the position panels without the force row."""
    system, r = _run(example_controller, "ur5_hybrid", 0.3, move_time=(0.05, 0.3))
    title = "hybrid"
    fig = plot(r, None, title=title)
    _check_rules(fig, r, title)
    labels = [ax.get_ylabel() for ax in panels(fig)]
    assert labels == ["position y, y_d (m)", "position error (mm)", "position rate error (mm/s)",
                      "angles y, y_d (rad)", "angle error (mrad)", "angle rate error (mrad/s)",
                      "contact force f, f_d (N)", "force error (N)", "force rate error (N/s)", "joint torque (N m)"]
    fr = int(r.force_rows[0])
    assert fr == 2
    force = _lines(_panel(fig, "contact force f, f_d (N)"))
    assert list(force) == ["fz", "fz ref"]
    assert np.array_equal(force["fz"], r.y[:, fr]) and np.array_equal(force["fz ref"], r.yd[:, fr])
    assert 5 < r.y[:, fr].mean() < 20  # N: the arm presses on the table
    assert np.array_equal(_lines(_panel(fig, "force error (N)"))["fz"], r.e[:, fr])
    assert list(_lines(_panel(fig, "position error (mm)"))) == ["x", "y"]  # not the force row


def test_leader_follower_draws_the_relative_error_and_its_rate(example_controller):
    """two_ur5_leader_follower: the leader's pose and error, then e_rel = y_right - y_left - d
    (mm, mrad) and its rate, the SimResult's rel / rel_rate records; both arms' torques."""
    system, r = _run(example_controller, "two_ur5_leader_follower", 0.3)
    title = "leader/follower"
    fig = plot(r, None, title=title)
    _check_rules(fig, r, title)
    labels = [ax.get_ylabel() for ax in panels(fig)]
    assert labels == ["leader position y, y_d (m)", "leader position error (mm)", "relative position error (mm)",
                      "relative velocity error (mm/s)", "leader angles y, y_d (rad)", "leader angle error (mrad)",
                      "relative angle error (mrad)", "relative angle rate error (mrad/s)",
                      "left joint torque (N m)", "right joint torque (N m)"]
    ax = _panel(fig, "relative position error (mm)")
    assert ax.get_title(loc="left").startswith("e_rel = y_right - y_left - d")
    rel = _lines(ax)
    rp = r.rel_positions.ravel()
    assert list(rel) == ["x", "y", "z"]
    drawn = np.stack([rel[n] for n in "xyz"], axis=1)
    assert np.array_equal(drawn, 1e3 * r.rel[:, rp])
    assert np.linalg.norm(drawn, axis=1).max() == pytest.approx(1e3 * r.max_relative_error(), rel=1e-12)
    rate = np.stack(list(_lines(_panel(fig, "relative velocity error (mm/s)")).values()), axis=1)
    assert np.array_equal(rate, 1e3 * r.rel_rate[:, rp])
    assert np.abs(drawn).max() > 1.0  # mm: the follower starts off its offset (q0 0.01 rad apart)
    ang = np.stack(list(_lines(_panel(fig, "relative angle error (mrad)")).values()), axis=1)
    assert np.array_equal(ang, 1e3 * r.rel[:, np.concatenate(r.angle_rows())])
    assert "shoulder_pan_joint" in _lines(_panel(fig, "right joint torque (N m)"))


def test_closed_chain_draws_the_object_pose_and_internal_wrench(example_controller):
    """two_planar3: the object's x, y and yaw against their references, the internal force
    and moment at each tip (the SimResult's internal record), each arm's torques."""
    system, r = _run(example_controller, "two_planar3", 0.2)
    title = "closed chain"
    fig = plot(r, None, title=title)
    _check_rules(fig, r, title)
    labels = [ax.get_ylabel() for ax in panels(fig)]
    assert labels == ["object position y, y_d (m)", "object position error (mm)", "object position rate error (mm/s)",
                      "object angles y, y_d (rad)", "object angle error (mrad)", "object angle rate error (mrad/s)",
                      "internal force (N)", "internal moment (N m)", "arm1 joint torque (N m)",
                      "arm2 joint torque (N m)"]
    pose = _lines(_panel(fig, "object position y, y_d (m)"))
    assert list(pose) == ["object x", "object y", "object x ref", "object y ref"]
    assert np.array_equal(pose["object x"], r.y[:, 0]) and np.array_equal(pose["object y ref"], r.yd[:, 1])
    force = _lines(_panel(fig, "internal force (N)"))
    assert list(force) == ["arm1 fx", "arm1 fy", "arm2 fx", "arm2 fy"]
    assert np.array_equal(force["arm2 fy"], r.internal[:, 4])
    assert np.array_equal(_lines(_panel(fig, "internal moment (N m)"))["arm2 mz"], r.internal[:, 5])


def test_voltage_draws_currents_and_voltages(example_controller):
    """puma560_voltage (its default run, shortened): the motor currents (A) and armature
    voltages (V) as recorded, the torques the motors put on the links."""
    system, r = _run(example_controller, "puma560_voltage", 0.05)
    title = "voltage"
    fig = plot(r, None, title=title)
    _check_rules(fig, r, title)
    cur = _lines(_panel(fig, "motor current (A)"))
    volt = _lines(_panel(fig, "armature voltage (V)"))
    assert list(cur) == list(r.joint_names) == list(volt)
    assert np.array_equal(np.stack(list(cur.values()), axis=1), r.current)
    assert np.array_equal(np.stack(list(volt.values()), axis=1), r.u)
    assert np.abs(r.current).max() > 0.1  # A: the motors hold the arm
    assert "G kt i" in _panel(fig, "joint torque (N m)").get_title(loc="left")


def test_flexible_draws_spring_deflections_in_their_units(example_controller):
    """two_planar3_flexible (a flexible closed chain): each arm's spring deflections theta - q
    in mrad (revolute joints), the internal-wrench outputs with their command; a prismatic
    joint's deflection goes to a panel of its own in mm."""
    system, r = _run(example_controller, "two_planar3_flexible", 0.05)
    title = "flexible"
    fig = plot(r, None, title=title)
    _check_rules(fig, r, title)
    labels = [ax.get_ylabel() for ax in panels(fig)]
    assert "arm1 spring deflection (mrad)" in labels and "arm2 spring deflection (mrad)" in labels
    assert "internal wrench y, y_d (N)" in labels and "internal wrench y, y_d (N m)" in labels
    ax = _panel(fig, "arm1 spring deflection (mrad)")
    assert "revolute" in ax.get_title(loc="left")
    d = np.stack(list(_lines(ax).values()), axis=1)
    assert np.array_equal(d, 1e3 * (r.theta - r.q)[:, :3])
    assert 1 < np.abs(d).max() < 100  # mrad: the springs hold the chain
    # the same record with arm2's last joint prismatic: its deflection in mm, said so
    rp = dataclasses.replace(r, revolute=np.r_[np.ones(5, bool), False])
    fig = plot(rp, None, title=title)
    mm = _panel(fig, "arm2 spring deflection (mm)")
    assert "prismatic" in mm.get_title(loc="left")
    assert np.array_equal(_lines(mm)["joint3"], 1e3 * (r.theta - r.q)[:, 5])
    assert list(_lines(_panel(fig, "arm2 spring deflection (mrad)"))) == ["joint1", "joint2"]
    assert "joint torque (N m) / force (N)" in _panel(fig, "arm2 joint torque (N m) / force (N)").get_ylabel()


@pytest.fixture(scope="module")
def vsc(example_controller):
    """002's circle: 0.3 s from rest, the window from 0.1 s."""
    return _run(example_controller, "two_planar3_circle", 0.3, window=(0.1, 0.3))


def test_variable_structure_draws_fn_fnd_and_the_sliding_variables(vsc):
    """002: r_p1, r_p2 named readably (the expression in the legend and footnote, m from the
    arc length, rad for yaw), f_n with f_nd (the start's force transient clipped off), the
    force error, s_p and s_f (the law's switching functions at the recorded ticks)."""
    from mac.laws.variable_structure import harness as surface
    from mac.harness.simulate import scenario_reference

    system, r = vsc
    title = "002"
    fig = surface.figure(system, r, title=title)
    _check_rules(fig, r, title)
    labels = [ax.get_ylabel() for ax in panels(fig)]
    assert labels == ["r_p, r_pd (m)", "motion error (mm)", "s_p (mm/s)", "r_p, r_pd (rad)", "motion error (mrad)",
                      "s_p (mrad/s)", "f_n, f_nd (N)", "force error (N)", "s_f (mm/s)", "arm1 joint torque (N m)",
                      "arm2 joint torque (N m)"]
    assert not any("sqrt" in label or "atan2" in label for label in labels)  # no raw expressions
    arc = _lines(_panel(fig, "r_p, r_pd (m)"))
    assert list(arc) == ["r_p1 = -sqrt(x**2 + y**2) * atan2(y, x)", "r_p1 ref (r_pd)"]
    assert np.array_equal(arc["r_p1 = -sqrt(x**2 + y**2) * atan2(y, x)"], r.y[:, 0])
    assert "r_p1 = -sqrt(x**2 + y**2) * atan2(y, x) (m)" in fig._supxlabel.get_text()
    assert "Phi = sqrt(x**2 + y**2) - 1 = 0" in fig._supxlabel.get_text()
    fn = _panel(fig, "f_n, f_nd (N)")
    lines = _lines(fn)
    assert np.array_equal(lines["f_n (plant)"], r.normal_force[:, 0]) and np.array_equal(lines["f_nd"], r.yd[:, 2])
    assert _clipped(fn) == CLIP_NOTE.format(0.1)  # f_n from rest: off-scale in the first ticks
    assert fn.get_ylim()[0] > r.normal_force[:, 0].min()
    s = surface.switching(system, r, scenario_reference(system, r.q[0]))
    assert s.shape == (len(r.t), 3)
    assert np.array_equal(_lines(_panel(fig, "s_f (mm/s)"))["s_f"], 1e3 * s[:, 0])
    assert np.array_equal(_lines(_panel(fig, "s_p (mm/s)"))["s_p1"], 1e3 * s[:, 1])
    assert np.array_equal(_lines(_panel(fig, "s_p (mrad/s)"))["s_p2"], 1e3 * s[:, 2])
    assert np.array_equal(_lines(_panel(fig, "motion error (mm)"))["r_p1"], 1e3 * r.e[:, 0])


def test_an_unknown_coordinate_unit_is_said_honestly(vsc):
    """A coordinate whose expression mixes units is in "(coordinate units)", its error unscaled."""
    system, r = vsc
    info = SurfaceInfo(expressions=["x + yaw", "yaw"], units=[coordinate_unit("x + yaw"), "rad"])
    fig = surface_figure(r, info, title="units")
    labels = [ax.get_ylabel() for ax in panels(fig)]
    assert labels[:2] == ["r_p, r_pd (coordinate units)", "motion error (coordinate units)"]
    assert np.array_equal(_lines(_panel(fig, "motion error (coordinate units)"))["r_p1"], r.e[:, 0])


@pytest.mark.parametrize("expr, unit", [("x", "m"), ("yaw", "rad"), ("-sqrt(x**2 + y**2) * atan2(y, x)", "m"),
                                        ("sqrt(x**2 + y**2) - 1", "m"), ("-(z + 0.25)", "m"),
                                        ("atan2(y, x)", "rad"), ("x * y", "m^2"), ("x / y", "1"),
                                        ("x + yaw", None), ("exp(x)", None), ("2 * pitch + 0.1", "rad")])
def test_coordinate_units_from_the_expression(expr, unit):
    assert coordinate_unit(expr) == unit


def test_adaptive_sliding_mode_draws_the_estimates_beside_the_plant(example_controller):
    """003: the object's mass and inertia estimates (the SimResult's state record, the law's
    persistent state per tick) beside the plant's 40 kg / 4 kg m^2, the link estimates that
    moved as beta / beta(0) beside the plant's ratio (links exact: 1), the force integral."""
    from mac.laws.variable_structure import harness as surface

    system, r = _run(example_controller, "two_planar3_circle_adaptive", 0.6, window=(0.1, 0.6),
                     move_time=(0.1, 0.6))
    title = "003"
    fig = surface.figure(system, r, title=title)
    _check_rules(fig, r, title)
    labels = [ax.get_ylabel() for ax in panels(fig)]
    assert labels == ["r_p, r_pd (m)", "motion error (mm)", "s_p (mm/s)", "r_p, r_pd (rad)", "motion error (mrad)",
                      "s_p (mrad/s)", "f_n, f_nd (N)", "force error (N)", "force error integral (N s)",
                      "object mass beta (kg)", "object inertia beta (kg m^2)", "link estimates beta / beta(0) (1)",
                      "arm1 joint torque (N m)", "arm2 joint torque (N m)"]
    beta = r.state[:, :-1]
    assert beta.shape[1] == 70  # 6 links and the object, 10 parameters each
    mass = _lines(_panel(fig, "object mass beta (kg)"))
    assert list(mass) == ["beta m", "plant |m|"]
    assert np.array_equal(mass["beta m"], beta[:, 60]) and mass["beta m"][0] == 20.0
    assert np.all(mass["plant |m|"] == 40.0)
    inertia = _lines(_panel(fig, "object inertia beta (kg m^2)"))
    assert list(inertia) == ["beta Izz", "plant |Izz|"]  # Ixx, Iyy: neither moved nor wrong
    assert np.array_equal(inertia["beta Izz"], beta[:, 69]) and np.all(inertia["plant |Izz|"] == 4.0)
    links = _panel(fig, "link estimates beta / beta(0) (1)")
    lines = _lines(links)
    assert lines.pop("plant |alpha| / beta(0) = 1").tolist() == [1.0] * len(r.t)
    assert lines, "no link estimate moved"
    est = surface.estimates(system)
    for name, v in lines.items():
        i = est["names"].index(name)
        assert np.allclose(v, beta[:, i] / beta[0, i], rtol=0, atol=1e-15)
        assert np.abs(v - 1).max() > 0.01
    assert np.array_equal(_lines(_panel(fig, "force error integral (N s)"))["int"], r.state[:, -1])


# ----------------------------------------------------------------------------- the tools

def test_status_spans_and_the_cli_panel_list(example_controller, tmp_path):
    """A status bit on some ticks: a span in every panel and the key; the file is written."""
    system, r = _run(example_controller, "puma560_table1", 1.0, window=(0.5, 1.0), move_time=(0.5, 1.0))
    status = np.zeros(len(r.t), int)
    status[10:20] = 1
    rs = dataclasses.replace(r, status=status)
    png = tmp_path / "p.png"
    fig = plot(rs, png, title="status")
    for ax in panels(fig):
        spans = [p for p in ax.patches if p.get_gid() == "status"]
        assert len(spans) == 1
        assert _extent(spans[0]) == pytest.approx((r.t[10], r.t[20]))
    key = next(ax for ax in fig.axes if ax.get_label() == "key")
    assert "status SINGULAR (damped)" in [t.get_text() for t in key.get_legend().get_texts()]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and 20_000 < png.stat().st_size < 400_000


def test_imports_stay_without_matplotlib():
    """import mac, its simulate harness and plots module load no matplotlib (mac --help stays fast)."""
    code = ("import sys, mac, mac.cli, mac.harness.simulate, mac.harness.plots, mac.laws.variable_structure.harness, mac.report; "
            "print('matplotlib' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"
