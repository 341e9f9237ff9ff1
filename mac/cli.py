"""The ``mac`` command line.

``mac compile SYSTEM.yaml [-o OUTDIR]``, ``mac verify SYSTEM.yaml``,
``mac simulate SYSTEM.yaml [--table] [--plot FILE]``,
``mac campaign SYSTEM.yaml --samples N --param-error E``.  Exit status: 0 ok, 1 a check failed
(or an internal error, one line; ``MAC_DEBUG=1`` shows its traceback), 2 bad input (one
line naming the file, the key path or option and what was expected), 130 interrupted.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import os
import signal
import sys
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING, Sequence

from . import __version__
from .errors import BuildError, DescribeError, MissingPrerequisite  # light: no NumPy or SymPy

if TYPE_CHECKING:
    from .describe import System

# numpy, SymPy, CasADi and Pinocchio are imported inside the functions, after main() has
# set up its handlers, so that Ctrl-C while they load is one line too, and mac --help and
# mac schema load none of them

__all__ = ["main"]


def _outdir(args: argparse.Namespace, system: System, suffix: str = "") -> Path:
    """The output folder: ``-o DIR`` or ``mac-out/NAME`` (not ``build/``, where the Python
    build tools write); a `suffix` (``_nolq`` of ``--table``) goes on the folder's name, so
    that ``-o DIR`` gives ``DIR`` and ``DIR_nolq`` beside it."""
    if not args.outdir:
        return Path("mac-out") / (system.name + suffix)
    out = Path(args.outdir)
    if not suffix:
        return out
    out = out if out.name else out.absolute()  # "-o ." has no name of its own
    return out.with_name(out.name + suffix)


def _compile(args: argparse.Namespace) -> int:
    # mac.compiler: CasADi, SymPy, python-control and matplotlib (~1 s), not loaded by mac --help
    from .build import cross_compile
    from .compiler import compile_stages
    from .describe import load_system

    system = load_system(args.system)
    out = _outdir(args, system)
    compile_stages(system, out, log=print, target=args.target)
    print(f"wrote {out}/c ({', '.join(sorted(p.name for p in (out / 'c').iterdir()))}) and the library "
          f"for Python in {out}/lib")
    if args.target:
        t0 = time.perf_counter()
        r = cross_compile(out, args.target)
        opt = next(f for f in r["flags"] if f.startswith("-O"))
        print(f"{args.target} ({' '.join(r['flags'][:4])} {opt}, codegen.optimize {r['optimize']}, "
              f"{time.perf_counter() - t0:.1f} s): "
              f"controller flash {r['flash']} B (.text + .rodata of {system.name}_control.o and "
              f"{system.name}_runtime.o; {r['flash_linked']} B after a --gc-sections link), RAM {r['ram']} B "
              f"(.data + .bss + the {r['work']} B work "
              f"struct); {system.name}_model.o (checks only) {r['model_flash']} B; objects in {out}/{args.target}")
        from .harness.firmware import tick_summary  # NumPy, the closed-loop harness

        print(tick_summary(system, out))
    return 0


def _count(args: argparse.Namespace, file: str, option: str, lo: int, hi: int) -> None:
    """Refuse an integer option outside [lo, hi] (0 states would verify nothing)."""
    v = getattr(args, option.lstrip("-").replace("-", "_"))
    if not lo <= v <= hi:
        raise DescribeError(file, option, f"expected a whole number in [{lo}, {hi}]; got {v}")


def _check_compiles(system: System, model) -> None:
    """The linearization stage of a compile, so that ``mac verify`` refuses a system that
    cannot compile (more outputs than joints, a closed form the engine rejects)."""
    # mac.compiler: CasADi, python-control and matplotlib (~1 s), not loaded by mac --help
    from .compiler import control_law
    from .linearize import LinearizationError

    where = system.path or "<memory>"
    try:
        control_law(system, model)
    except LinearizationError as exc:
        raise DescribeError(where, "task", f"the outputs cannot be linearized: {exc}") from None


def _verify(args: argparse.Namespace) -> int:
    # mac.harness: CasADi, Pinocchio, SciPy and mac.describe's NumPy and SymPy, not loaded by mac --help
    from .describe import load_system
    from .harness import verify_model
    from .harness.verify import float_torque_error, verify_surface
    from .model import build_model

    _count(args, args.system, "--states", 1, 100_000)
    _count(args, args.system, "--seed", 0, 2 ** 32 - 1)
    t0 = time.perf_counter()
    system = load_system(args.system)
    t1 = time.perf_counter()
    model = build_model(system)
    _check_compiles(system, model)
    t2 = time.perf_counter()
    print(f"{system.name}: {len(system.arms)} arm(s), nq = {model.nq}, ny = {model.ny}"
          f"  (describe {1e3 * (t1 - t0):.0f} ms, model {1e3 * (t2 - t1):.0f} ms)")
    counts = model.instruction_counts()
    print("SX instructions: " + ", ".join(f"{k} {v}" for k, v in counts.items()))
    report = verify_model(model, n=args.states, seed=args.seed)
    print(f"against Pinocchio:\n{report.table()}")
    ok = report.ok
    if system.object is not None and system.object.constraint is not None:
        if system.simulation is None or system.simulation.object_pose is None:
            print("object on a surface: no simulate.object_pose to sample around; the check against "
                  "the surface plant is skipped")
        else:
            surf = verify_surface(model, n=min(args.states, 50), seed=args.seed)
            print("object on a surface, the reduced model (D nu' + E = B tau - J_phi' f_n, Phi'' = 0) "
                  f"against the plant's constraint dynamics (SurfacePlant, the model's object):\n{surf.table()}")
            ok = ok and surf.ok
    if system.codegen.real == "float":
        err, n = float_torque_error(system, states=min(args.states, 100), seed=args.seed)
        print(f"float build against the double build: max torque error {err:.3e} relative "
              f"(largest |tau| difference / largest |tau|, {n} states, step with an offset reference)")
    return 0 if ok else 1


def _closed_loop_system(system, file, command: str):
    """`system`, refused (exit 2) where `command` has no run for its law yet
    (:meth:`mac.laws.protocol.Law.campaign_refusal`)."""
    from .laws import law_of  # the law registry: loaded with the system file, not loaded by mac --help

    why = law_of(system).campaign_refusal(system)
    if why is not None:
        raise DescribeError(file, "controller.formulation", f"{system.controller.formulation}: mac {command} "
                            f"{why}; expected another formulation "
                            "(mac compile, verify, simulate, bench and report take this one)")
    return system


def _period_warning(system, rate: float | None) -> str | None:
    """Why the integrals of controller.lq.integral / force_integral would sum at another rate
    than this run ticks, or the sampled voltage law (controller.sampled) is discretized over
    another tick (controller.period is not 1 / rate), or None."""
    c = system.controller
    period = getattr(c.options, "period", None)
    integral = bool((c.lq or {}).get("integral")) or bool(getattr(c.options, "force_integral", False))
    sampled = bool(getattr(c.options, "sampled", False))
    if not (integral or sampled) or period is None:
        return None
    if rate is None:
        return ("controller.sampled: the law is discretized over controller.period "
                f"({period:g} s) and this run calls it at every integration stage (rate 0): it is not "
                "the exact continuous law there (set a rate of 1 / controller.period)") if sampled else None
    if math.isclose(period * rate, 1.0, rel_tol=1e-9):
        return None
    if not integral:
        return (f"controller.period is {period:g} s, this run ticks every {1 / rate:g} s ({rate:g} Hz): the "
                f"sampled law (controller.sampled) is discretized over another tick than it is held for "
                f"(set controller.period: {1 / rate:g})")
    return (f"controller.period is {period:g} s, this run ticks every {1 / rate:g} s ({rate:g} Hz): the "
            f"integrals sum {period * rate:g} times too fast, which moves the channels' poles "
            f"(set controller.period: {1 / rate:g})")


def _simulate(args: argparse.Namespace) -> int:
    # mac.compiler and the harness: CasADi, Pinocchio, python-control, matplotlib (~1.5 s), not loaded by mac --help
    import numpy as np
    from .build import Controller
    from .compiler import compile_stages
    from .describe import check_perturbation, check_rate, load_system
    from .harness.fastsim import choose_loop, fallback_reason
    from .harness.lawharness import harness_of
    from .harness.loop import reading_words
    from .harness.paper import is_paper_system, is_table2_system, table2_lines, table_lines, with_coordinator
    from .harness.plants import scaled_params
    from .harness.plots import panels
    from .laws import law_of
    from .model import build_model
    from .harness.simulate import (NoDefaultError, check_contact_stiffness, choose_default, reference_summary,
                                   report, status_summary)

    file = args.system
    if args.perturbation is not None:
        check_perturbation(args.perturbation, lambda m: DescribeError(file, "--perturbation", m))
    if args.rate is not None and not (math.isfinite(args.rate) and args.rate >= 0):
        raise DescribeError(file, "--rate", f"expected a rate >= 0 Hz (0: the controller at "
                                            f"every integration stage); got {args.rate:g}")
    if args.plot:
        _check_plot_path(file, args.plot)
    system = load_system(args.system)
    sim = system.simulation
    law = law_of(system)
    fail = lambda key, why: DescribeError(file, key, why)
    law.check_simulation(system, sim, fail)
    choice = None
    if sim is None:
        # q = 0 is a singular start for many arms (UR, Kinova): a conditioned start and a
        # small move instead, said on stdout (mac.harness.simulate.choose_default)
        try:
            choice = choose_default(system, build_model(system))
        except NoDefaultError as exc:
            raise DescribeError(file, "simulate", str(exc)) from None
        sim = choice.simulation
        system = dataclasses.replace(system, simulation=sim)
    if args.rate is not None:
        rate = None if args.rate == 0 else \
            check_rate(args.rate, sim.dt, lambda m: DescribeError(file, "--rate", m))
        sim = dataclasses.replace(sim, rate=rate)
        system = dataclasses.replace(system, simulation=sim)
    law.check_simulation(system, sim, fail)
    check_contact_stiffness(system, sim, lambda key, why: DescribeError(file, key, why))
    mujoco = args.plant == "mujoco"
    if mujoco:  # MuJoCo's plant (mac.harness.mujoco_plant): one run of the simulate: block
        from .harness.mujoco_plant import unsupported
        if args.table:
            raise DescribeError(file, "--table", "--plant pinocchio (the tables perturb the links: "
                                                 "the MuJoCo plant has the description's)")
        if args.perturbation:
            raise DescribeError(file, "--perturbation", "0 with --plant mujoco (the MuJoCo plant's "
                                                        "links are the description's)")
        if args.loop == "compiled":
            raise DescribeError(file, "--loop", "auto or python with --plant mujoco (the compiled loop "
                                                "is on Pinocchio)")
        why = unsupported(system)
        if why is not None:
            raise DescribeError(file, why[0], f"{why[1]} with --plant mujoco")
    warn = _period_warning(system, sim.rate)
    if warn:
        print(f"warning: {warn}")
    if choice is not None:
        print(dataclasses.replace(choice, simulation=sim).describe(system))
    mode = "continuous control" if sim.rate is None else f"{sim.rate:g} Hz"
    runs, results = [], []  # every run's status, for the verdict, and the runs
    fast, not_fast = choose_loop("python" if args.python_loop or mujoco else args.loop)

    def loop_line(ctrl) -> str:
        if mujoco:
            return "loop: Python on MuJoCo (mac.harness.mujoco_plant: MuJoCo's arms, contact solver and sensors)"
        why = not_fast if not fast else fallback_reason(ctrl, system)
        return ("loop: compiled (C++ on Pinocchio, mac.harness.fastsim)" if why is None
                else f"loop: Python (mac.harness.simulate; {why})")
    if args.table and law.pairs:
        # Table 2 of 001: per (leader, follower) column, with and without the coordinator
        o = system.controller.options
        follower = ", ".join(a.name for a in system.arms if a.name != o.leader)
        res, outs = [], []
        for on in (True, False):
            sys_i = system if on else with_coordinator(system, on=False)
            out = _outdir(args, system, "" if on else "_nocoord")
            compile_stages(sys_i, out, log=print)
            outs.append(out)
            ctrl = Controller(out)
            res.append({})
            for a, b in sim.table:
                # (b: every follower's)
                r = _scenario(file, ctrl, sys_i, 0.0, fast, params=scaled_params(
                    sys_i, {o.leader: a, **{f.name: b for f in system.arms if f.name != o.leader}}))
                res[-1][(a, b)] = r
                runs.append(r.status)
                results.append(r)
        extra = f"; max errors over {sim.window[0]:g}-{sim.window[1]:g} s" if sim.window else ""
        print(f"controllers in {outs[0]} (with the coordinator) and {outs[1]} (without); {sim.duration:g} s "
              f"at {mode}, RK4 dt {1e3 * sim.dt:g} ms, plant masses and inertias of {o.leader} / {follower} "
              f"x (1 + a) / (1 + b){extra}\n")
        print("\n".join(table2_lines(res[0], res[1], is_table2_system(system))))
        status = np.concatenate(runs)
        print(f"status over the {len(runs)} runs: {status_summary(status, law.status_words)[0]}")
        print(loop_line(ctrl))
    elif args.table:
        rows = []
        outs = []
        for lq_on in (True, False):
            sys_i = system if lq_on else dataclasses.replace(
                system, controller=dataclasses.replace(system.controller, lq=None))
            out = _outdir(args, system, "" if lq_on else "_nolq")
            compile_stages(sys_i, out, log=print)
            outs.append(out)
            ctrl = Controller(out)
            for p in sim.table:
                r = _scenario(file, ctrl, sys_i, p, fast)
                rows.append((lq_on, p, r))
                runs.append(r.status)
                results.append(r)
        extra = "".join([f", actuators x {sim.torque_scale:g}" if sim.torque_scale != 1.0 else "",
                         f"; max errors over {sim.window[0]:g}-{sim.window[1]:g} s" if sim.window else ""])
        print(f"controllers in {outs[0]} (with LQ) and {outs[1]} (without); {sim.duration:g} s "
              f"at {mode}, RK4 dt {1e3 * sim.dt:g} ms, plant masses and inertias x (1 + error){extra}\n")
        with_lq = {p: r for on, p, r in rows if on}
        without = {p: r for on, p, r in rows if not on}
        print("\n".join(table_lines(with_lq, without, is_paper_system(system))))
        status = np.concatenate(runs)
        print(f"status over the {len(runs)} runs: {status_summary(status, law.status_words)[0]}")
        print(loop_line(ctrl))
    else:
        out = _outdir(args, system)
        compile_stages(system, out, log=print)
        print(f"controller in {out} (C in {out}/c, library in {out}/lib)")
        ctrl = Controller(out)
        p = args.perturbation if args.perturbation is not None else sim.perturbation
        if mujoco:
            from .harness.mujoco_plant import run_scenario_mujoco
            from .harness.simulate import PlannedEndError
            try:
                r = run_scenario_mujoco(ctrl, system)
            except PlannedEndError as exc:  # a run shorter than its planned move: bad input
                raise DescribeError(file, exc.key, exc.why) from None
        else:
            r = _scenario(file, ctrl, system, p, fast)
        runs.append(r.status)
        results.append(r)
        motors = {"voltage": ", DC motors (voltage input; motor constants exact)",
                  "flexible": ", flexible joints (springs and rotors exact)"}.get(r.actuation, "")
        lh = harness_of(system)
        motors += lh.plant_note(system) + reading_words(sim.measurement)
        print(f"simulated {r.t[-1]:g} s ({mode}, RK4 dt {1e3 * sim.dt:g} ms, " +
              ("MuJoCo's plant" if mujoco else f"plant masses and inertias x {1 + p:g}") + f"{motors}):")
        line = reference_summary(system, r.q[0], max(getattr(ctrl, "relative_degree", None) or (2,)))
        if line is not None:  # (a planned or tabulated reference only: other runs print as before)
            print(line)
        print("\n".join(report(r, system)))
        print(loop_line(ctrl))
        if args.plot:
            src = f"{lh.figure_source}, " if lh.figure_source else ""
            axes = panels(lh.figure(system, r, args.plot, perturbation=p, title=f"{system.name}: {r.t[-1]:g} s "
                                    f"at {mode}, plant x {1 + p:g}{lh.plant_note(system)}"))
            print(f"wrote {args.plot} ({src}{len(axes)} panels: {', '.join(a.get_ylabel() for a in axes)})")
    gone = [why for why in (r.diverged() for r in results) if why]
    if gone:  # whatever the status bits: a loop that did worse than not moving has failed
        where = "" if len(results) == 1 else f" in {len(gone)} of the {len(results)} runs, the first"
        print(f"mac: the closed loop diverged{where}: {gone[0]}; exit 1", file=sys.stderr)
        return 1
    _, degraded = status_summary(np.concatenate(runs))
    if degraded and not args.allow_singular:
        print("mac: the controller did not apply its exact law on every tick (damped, held or "
              "non-finite: see status above); exit 1 (--allow-singular accepts such a run)",
              file=sys.stderr)
        return 1
    return 0


def _scenario(file: str, ctrl, system: System, perturbation: float, fast: bool = False, params=None):
    """:func:`mac.harness.simulate.run_scenario` (``fast``: the compiled loop where it covers
    the system; ``params``: the plant's link parameters); an object pose the arms cannot reach
    is bad input (the closure IK of the closed chain), not a bug, and so is a run shorter than
    its planned move (:func:`mac.harness.simulate.check_planned_end`)."""
    # the harness: CasADi and Pinocchio, not loaded by mac --help
    from .harness.simulate import PlannedEndError, run_scenario

    try:
        return run_scenario(ctrl, system, perturbation=perturbation, fast=fast, params=params)
    except PlannedEndError as exc:
        raise DescribeError(file, exc.key, exc.why) from None
    except ValueError as exc:
        if str(exc).startswith("closure:"):
            raise DescribeError(file, "simulate.object_pose", f"expected a pose every arm can "
                                f"reach; {exc}") from None
        raise


_PLOT_FORMATS = ("png", "pdf", "svg", "svgz", "eps", "ps", "jpg", "jpeg", "tif", "tiff", "webp", "pgf")


def _check_plot_path(file: str, plot: str) -> None:
    """Refuse a plot path that cannot be written, before the simulation rather than after."""
    p = Path(plot)
    fail = lambda m: DescribeError(file, "--plot", m)
    if p.suffix.lower().lstrip(".") not in _PLOT_FORMATS:
        raise fail(f"expected an image file name ending in .{', .'.join(_PLOT_FORMATS[:4])}, ...; "
                   f"got '{plot}'")
    folder = p.parent
    if not folder.is_dir():
        raise fail(f"expected a path in an existing folder; '{folder}' is not one")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise fail(f"expected a path in a writable folder; '{folder}' is not writable")
    if p.is_dir() or (p.exists() and not os.access(p, os.W_OK)):
        raise fail(f"expected a writable file; '{plot}' is "
                   + ("a folder" if p.is_dir() else "not writable"))


def _campaign(args: argparse.Namespace) -> int:
    """``mac campaign``: a robustness campaign (:mod:`mac.campaign`), or one sample again."""
    # mac.campaign: the harness (CasADi, Pinocchio, SciPy), mac.describe (NumPy, SymPy): not loaded by mac --help
    import json
    from .campaign import CampaignError, rerun, run_campaign
    from .describe import load_system
    from .files import check_output_file, write_atomic
    from .harness.lawharness import harness_of

    file = args.system
    fail = lambda option, m: DescribeError(file, option, m)
    if args.rerun is None and args.samples is None:
        raise fail("--samples", "expected the number of samples (or --rerun INDEX)")
    if args.out is not None:  # before the campaign: a path that cannot be written fails now
        out_path = check_output_file(args.out, lambda m: fail("--out", m))
    try:
        system = _closed_loop_system(load_system(file), file, "campaign")
        if args.rerun is not None:
            r = rerun(system, args.rerun, args.param_error, args.seed, distribution=args.distribution,
                      duration=args.duration, viscous=args.viscous, coulomb=args.coulomb,
                      stiffness=args.stiffness_error, motor=args.motor_error,
                      friction_error=args.friction_error, outdir=args.outdir)
            print(f"sample {r.index} (parameter error +-{args.param_error:g}, {args.distribution}, "
                  f"seed {args.seed}):")
            for c, word in (("lq", "with LQ"), ("nolq", "without LQ")):
                m = r.metrics[c]
                cells = [f"{x.label} {'-' if m[x.key] is None else f'{x.scale * m[x.key]:.6g}'} {x.unit}"
                         for x in harness_of(system).metrics()]
                print(f"  {word}: " + ", ".join(cells) + f", status {m['status']}"
                      + (f", {m['error']}" if m["error"] and m["error"].startswith("diverged: ") else
                         f", error: {m['error']}" if m["error"] else ""))
            print("  relative errors drawn: " + json.dumps(
                {k: {kk: [round(x, 6) for x in __import__('numpy').ravel(vv)] for kk, vv in v.items()}
                 for k, v in r.errors.items()}))
            if args.out:
                write_atomic(out_path, json.dumps(r.to_dict(), indent=1))
                print(f"wrote {args.out}")
            return 0
        res = run_campaign(system, args.samples, args.param_error, args.seed,
                           distribution=args.distribution, workers=args.workers,
                           scheduler=args.scheduler, duration=args.duration, viscous=args.viscous,
                           stiffness=args.stiffness_error, motor=args.motor_error,
                           friction_error=args.friction_error,
                           coulomb=args.coulomb, outdir=args.outdir, progress=not args.quiet)
    except CampaignError as exc:
        raise fail(exc.option, exc.message) from None
    where = f"Dask scheduler {res.scheduler}" if res.scheduler else f"{res.workers} worker(s)"
    runs = (1 if res.one else 2) * len(res.samples)
    print(res.table())
    print(f"{runs} closed loops in {res.elapsed:.1f} s on {where} ({runs / res.elapsed:.3g} loops/s); "
          f"loop: {res.loop}")
    again = (f" --param-error {args.param_error:g} --seed {args.seed} --distribution {args.distribution}"
             + (f" --duration {args.duration:g}" if args.duration else "")
             + (f" --viscous {args.viscous:g}" if args.viscous else "")
             + (f" --coulomb {args.coulomb:g}" if args.coulomb else "")
             + (f" --stiffness-error {args.stiffness_error:g}" if args.stiffness_error else "")
             + (f" --motor-error {args.motor_error:g}" if args.motor_error else "")
             + (f" --friction-error {args.friction_error:g}" if args.friction_error else ""))
    worst = max((w for w in res.worst if w.metric == "position"), key=lambda w: w.value, default=None)
    if worst is not None:
        print(f"rerun one sample: mac campaign {file} --rerun {worst.index}{again}")
    lost = next((x for c in ("lq", "nolq") for x in res.lost(c)), None)
    if lost is not None:
        print(f"rerun the first that diverged or failed: mac campaign {file} --rerun {lost[0]}{again}")
    if args.out:
        res.to_json(out_path)
        print(f"wrote {args.out} (every sample's parameters and metrics)")
    return 0


def _bench(args: argparse.Namespace) -> int:
    # mac.harness.bench: the compiler and Pinocchio (~1 s), not loaded by mac --help
    from .describe import load_system
    from .harness.bench import bench
    from .harness.pycall import python_call_bench

    _count(args, args.system[0], "--iterations", 1, 100_000_000)
    if args.python:  # the call from Python (the extension, ctypes before) beside pinocchio.rnea
        for path in args.system:
            print(python_call_bench(load_system(path), rnea=not args.no_reference).summary(), flush=True)
        return 0
    for path in args.system:
        try:
            r = bench(load_system(path), iterations=args.iterations, anchor=not args.no_reference)
        except MissingPrerequisite as exc:
            raise MissingPrerequisite(f"{exc} (or mac bench --no-reference: mac's tick alone)") from None
        print(r.summary(), flush=True)
    return 0


def _report(args: argparse.Namespace) -> int:
    """``mac report``: one self-contained HTML file (mac.report.build_report)."""
    # mac.report: the law registry and mac.files (its sections load the rest), not loaded by mac --help
    from .report import SECTIONS, build_report, check_output_path

    file = args.system
    out = args.output or f"{Path(file).stem}-report.html"
    check_output_path(out, file)  # before anything loads: a bad -o costs nothing
    _count(args, file, "--states", 1, 100_000)
    _count(args, file, "--seed", 0, 2 ** 32 - 1)
    _count(args, file, "--iterations", 1, 100_000_000)
    if args.campaign is not None:
        _count(args, file, "--campaign", 1, 10_000_000)
    sections = None
    if args.sections:
        sections = [k.strip() for k in args.sections.split(",") if k.strip()]
        bad = [k for k in sections if k not in SECTIONS]
        if bad or not sections:
            raise DescribeError(file, "--sections", f"expected a comma-separated list of "
                                f"{', '.join(SECTIONS)}; got '{args.sections}'")
    t0 = time.perf_counter()
    r = build_report(file, out, sections=sections, states=args.states, seed=args.seed,
                     duration=args.duration, bench=not args.no_bench, reference=args.bench_reference,
                     iterations=args.iterations, campaign=args.campaign,
                     campaign_json=args.campaign_json, param_error=args.param_error,
                     log=lambda m: print(m, flush=True))
    for v in r.verdicts:
        print(f"  {v}")
    print(f"wrote {r.path} ({r.path.stat().st_size // 1024} KiB, {r.figures} figure(s), "
          f"{time.perf_counter() - t0:.1f} s)")
    if not r.ok:
        print("mac: a check failed (model check or closed loop, see the report's verdicts); exit 1",
              file=sys.stderr)
    return 0 if r.ok else 1


def _schema_cmd(args: argparse.Namespace) -> int:
    """``mac schema``: every key of the system file (or its JSON Schema, or Markdown)."""
    from . import schema  # light (no NumPy, SymPy or CasADi), but the law registry: not for mac --help

    print(schema.json_text() if args.json else schema.markdown() if args.markdown else schema.text(),
          end="\n" if not args.json else "")
    return 0


def _explain(args: argparse.Namespace) -> int:
    """``mac explain KEY``: one key's type, unit, default and meaning."""
    from . import schema  # light (no NumPy, SymPy or CasADi), but the law registry: not for mac --help

    try:
        print(schema.explain(args.key))
    except schema.UnknownKey as exc:
        hint = f" (did you mean '{exc.near[0]}'?)" if exc.near else ""
        raise _UsageError(f"unknown key '{args.key}'{hint}; 'mac schema' lists every key",
                          "explain") from None
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    parser = _Parser(prog="mac", description="multi-arm controller compiler")
    parser.add_argument("--version", action="version", version=f"mac {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    p = sub.add_parser("compile", help="compile a system file into C (OUTDIR/c) and a library")
    p.add_argument("system", help="system file (YAML)")
    p.add_argument("-o", "--outdir", help="output folder (default mac-out/NAME)")
    p.add_argument("--target", choices=["cortex-m4f"],
                   help="also cross-compile OUTDIR/c and report flash and RAM (needs arm-none-eabi-gcc), and "
                        "the instructions of one tick on the emulated chip (needs qemu-system-arm)")
    p.set_defaults(run=_compile)
    p = sub.add_parser("verify", help="compare the symbolic model with Pinocchio at random states")
    p.add_argument("system", help="system file (YAML)")
    p.add_argument("--states", type=int, default=200, help="number of random states (200)")
    p.add_argument("--seed", type=int, default=0, help="random seed (0)")
    p.set_defaults(run=_verify)
    p = sub.add_parser(
        "simulate", help="compile, then run the C controller on a Pinocchio plant",
        description="Compile SYSTEM.yaml, then run its C controller on a Pinocchio plant (the "
        "simulate: block; without one, a start with sigma_min/sigma_max of dy/dq above 1e-2 "
        "and a quintic move of +5 cm x, +0.1 rad yaw over 1 s, said on stdout).",
        epilog="Exit status: 0 when every tick applied the exact law (status 0) or only "
        "clipped a torque to its limit (SATURATED, reported, not a failure: the limits are "
        "asked for by controller.torque_limits); 1 when a tick was damped near a singularity "
        "(SINGULAR), held (HELD) or non-finite (NONFINITE_*), unless --allow-singular, and "
        "always when the loop diverged (states not finite, or a position error beyond the move "
        "itself); 2 bad input, or no simulate: block and no conditioned default start.")
    p.add_argument("system", help="system file (YAML)")
    p.add_argument("-o", "--outdir", help="output folder (default mac-out/NAME; --table also "
                   "writes OUTDIR_nolq)")
    p.add_argument("--table", action="store_true",
                   help="parameter-error table with and without the LQ loop (beside Table 1 of "
                   "paper 001 for its PUMA 560; mac's own columns for any other system); "
                   "leader_follower: per (leader, follower) column with and without the "
                   "coordinator (beside Table 2 of 001 for its two PUMA 560)")
    p.add_argument("--perturbation", type=float, help="plant parameter error, e.g. 0.1")
    p.add_argument("--rate", type=float, help="control rate in Hz (0 = every integration stage)")
    p.add_argument("--plot", help="write a plot (PNG, PDF, SVG...): the outputs and their "
                   "references, errors and rates, and the law's own quantities (force and f_d, "
                   "the relative error, f_n and the sliding variables, 003's estimates, currents, "
                   "spring deflections), torques; simulate.window shaded, status events marked "
                   "(mac.harness.plots)")
    p.add_argument("--allow-singular", action="store_true",
                   help="exit 0 even when the controller damped or held the torque on some ticks")
    p.add_argument("--loop", choices=("auto", "compiled", "python"), default="auto",
                   help="the closed loop: compiled (C++ on Pinocchio, mac.harness.fastsim; built "
                   "once, a few minutes), python (mac.harness.simulate), or auto (default): the "
                   "compiled one once it is built, else the Python one while it is built in the "
                   "background (MAC_BACKGROUND_BUILD=0: not)")
    p.add_argument("--python-loop", action="store_true", help="the same as --loop python")
    p.add_argument("--plant", choices=("pinocchio", "mujoco"), default="pinocchio",
                   help="the plant: pinocchio (default; the law's plant in mac.harness.plants) or mujoco "
                        "(mac.harness.mujoco_plant: the arms rebuilt in MuJoCo, its soft contact on the "
                        "planes and faces, its sensors; torque-driven free arms, one run, Python loop)")
    p.set_defaults(run=_simulate)
    p = sub.add_parser("bench", help="per-tick time of <name>_step in C beside the Pinocchio reference")
    p.add_argument("system", nargs="+", help="system file(s) (YAML)")
    p.add_argument("--iterations", type=int, default=200000, help="ticks per batch (200000)")
    p.add_argument("--no-reference", action="store_true", help="skip the Pinocchio reference (csrc/reference)")
    p.add_argument("--python", action="store_true",
                   help="time the calls from Python instead: ctrl.step, ctrl.step_x (the compiled extension), "
                   "the ctypes call of before, pinocchio.rnea and the C tick (step_many per state)")
    p.set_defaults(run=_bench)
    p = sub.add_parser(
        "campaign", help="robustness campaign: the closed loop under drawn plant parameters",
        description="Compile SYSTEM.yaml with and without its LQ corrector, draw --samples plant "
        "parameter sets (every link's mass, centre of mass and inertia independently, a closed "
        "chain's object too; relative errors within +-E; with --viscous/--coulomb the joints' friction), run the simulate: block (or the "
        "default run) on each and print percentiles (50/90/99/max) of the max position, "
        "orientation and velocity errors and of the peak torque, and the worst samples.",
        epilog="Deterministic for a seed whatever --workers or --scheduler. Exit status: 0 done, "
        "2 bad input.")
    p.add_argument("system", help="system file (YAML)")
    p.add_argument("--samples", type=int, help="number of parameter sets")
    p.add_argument("--param-error", type=float, required=True,
                   help="largest relative parameter error E in [0, 1), e.g. 0.3")
    p.add_argument("--seed", type=int, default=0, help="random seed (0)")
    p.add_argument("--distribution", choices=["uniform", "normal"], default="uniform",
                   help="relative errors uniform on [-E, E] (default) or normal, sd E/3, truncated at +-E")
    p.add_argument("--workers", type=int, help="local processes (default: every core)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on a Dask cluster (tcp://HOST:8786; needs pip install 'mac[campaign]')")
    p.add_argument("--duration", type=float, help="simulated time per run, s (default the run's)")
    p.add_argument("--stiffness-error", type=float, default=0.0, metavar="S",
                   help="elastic joints: every spring K x (1 + d), d drawn within +-S per joint (0)")
    p.add_argument("--motor-error", type=float, default=0.0, metavar="E",
                   help="voltage-driven arms: every motor's kt, ke, R, L x (1 + d), d drawn within +-E per joint (0)")
    p.add_argument("--friction-error", type=float, default=0.0, metavar="E",
                   help="arms with arms[].friction (compensated by the law): the plant's b, fc x (1 + d), "
                        "d drawn within +-E per joint (0)")
    p.add_argument("--viscous", type=float, default=0.0, metavar="B",
                   help="joint viscous friction the controller does not model, drawn per joint in [0, B] N m s/rad (0)")
    p.add_argument("--coulomb", type=float, default=0.0, metavar="F",
                   help="joint Coulomb friction (F tanh(qd / 0.05 rad/s)), drawn per joint in [0, F] N m (0)")
    p.add_argument("--out", help="write every sample's parameters and metrics as JSON")
    p.add_argument("--rerun", type=int, metavar="INDEX", help="run sample INDEX alone and print it")
    p.add_argument("-o", "--outdir", help="where to compile (OUTDIR and OUTDIR_nolq; default a temporary folder)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=_campaign)
    p = sub.add_parser(
        "report", help="one self-contained HTML report: system, model check, closed loop, "
        "paper table, campaign, tick time, footprint",
        description="Compile SYSTEM.yaml into a temporary folder and write one HTML file that "
        "opens offline (inline CSS, embedded PNG figures): the system, the model check against "
        "Pinocchio (mac verify), a closed-loop run with its plots (mac simulate), Table 1 of paper "
        "001 beside mac's for its PUMA 560, the robustness campaign (with --campaign or "
        "--campaign-json), the tick time (mac bench) and the Cortex-M4F footprint.",
        epilog="Exit status: 0 written; 1 written, but the model check failed or the closed loop "
        "left the exact law; 2 bad input (nothing written).")
    p.add_argument("system", help="system file (YAML)")
    p.add_argument("-o", "--output", help="the HTML file (default NAME-report.html, NAME the file's stem)")
    p.add_argument("--states", type=int, default=200, help="random states of the model check (200)")
    p.add_argument("--seed", type=int, default=0, help="random seed of the model check and campaign (0)")
    p.add_argument("--duration", type=float, help="simulated time of the closed-loop run, s "
                   "(default: the simulate: block's; the paper table keeps the file's)")
    p.add_argument("--no-bench", action="store_true", help="skip the tick timing and callgrind (a few seconds)")
    p.add_argument("--bench-reference", action="store_true",
                   help="time the Pinocchio reference beside the tick (built on first use: minutes, once)")
    p.add_argument("--iterations", type=int, default=200000, help="ticks per timed batch (200000)")
    p.add_argument("--campaign", type=int, metavar="N", help="run a robustness campaign of N samples (mac.campaign)")
    p.add_argument("--campaign-json", metavar="FILE", help="a campaign saved by CampaignResult.to_json()")
    p.add_argument("--param-error", type=float, help="the campaign's plant parameter error (its default)")
    p.add_argument("--sections", help="comma-separated subset: system,verify,simulate,paper,campaign,bench,footprint")
    p.set_defaults(run=_report)
    p = sub.add_parser("schema", help="every key of the system file: type, unit, default, meaning",
                       description="Print every key of the system file with its type, unit, "
                       "default and meaning (generated from the validator's schema, mac/schema.py).")
    fmt = p.add_mutually_exclusive_group()
    fmt.add_argument("--json", action="store_true",
                     help="print the JSON Schema (draft 2020-12) of the file instead")
    fmt.add_argument("--markdown", action="store_true",
                     help="print the Markdown table of docs/system-file.md")
    p.set_defaults(run=_schema_cmd)
    p = sub.add_parser("explain", help="one key of the system file, e.g. controller.lq.horizon")
    p.add_argument("key", help="a key path: controller.lq.horizon, arms[].dh[].m, arms[0].base.xyz")
    p.set_defaults(run=_explain)
    previous = _install_interrupt_handler()
    try:
        return _run(parser, argv)
    except KeyboardInterrupt:  # first: the handlers below may not be imported yet
        _INTERRUPT["handled"] = True
        print("mac: interrupted", file=sys.stderr)
        return 130
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)


# Ctrl-C raises KeyboardInterrupt, so that compiles clean up their temporaries on the way out;
# but a C extension that checks for signals inside a long call (CasADi, Pinocchio) may turn the
# KeyboardInterrupt into an error of its own and go on (seen: 1 in 20 mac verify runs ran to
# the end).  A watchdog started by the handler ends the process if the interrupt has not
# reached main() within a few seconds.
_INTERRUPT: dict[str, bool] = {"handled": False}
_INTERRUPT_GRACE = 3.0  # s


def _install_interrupt_handler():
    """SIGINT -> KeyboardInterrupt plus the watchdog; returns the previous handler (None off
    the main thread, where signal handlers cannot be set)."""
    if threading.current_thread() is not threading.main_thread():
        return None
    _INTERRUPT["handled"] = False

    def watchdog() -> None:
        time.sleep(_INTERRUPT_GRACE)
        if not _INTERRUPT["handled"]:
            os.write(2, b"mac: interrupted\n")
            os._exit(130)

    def handler(signum, frame):  # noqa: ANN001 (the signal module's signature)
        threading.Thread(target=watchdog, daemon=True).start()
        raise KeyboardInterrupt

    return signal.signal(signal.SIGINT, handler)


def _run(parser: argparse.ArgumentParser, argv: Sequence[str] | None) -> int:
    """Parse and run one command; bad input, build errors and bugs end in one line."""
    try:
        args = parser.parse_args(argv)
        return args.run(args)
    except (DescribeError, MissingPrerequisite) as exc:
        print(f"mac: error: {exc}", file=sys.stderr)
        return 2
    except BuildError as exc:
        print(f"mac: {exc}", file=sys.stderr)
        return 1
    except _UsageError as exc:
        print(f"mac: error: {exc} (see mac {exc.command} --help)".replace("mac  ", "mac "), file=sys.stderr)
        return 2
    except BrokenPipeError:  # mac schema | head: the reader has gone, as SIGPIPE would say
        try:
            sys.stdout = open(os.devnull, "w")  # no second error when Python flushes at exit
        except OSError:
            pass
        return 141  # 128 + SIGPIPE, what a program killed by the closed pipe returns
    except Exception as exc:  # a bug, not bad input: one line, the traceback on request
        if os.environ.get("MAC_DEBUG"):
            raise
        text = " ".join(str(exc).split())
        text = text if len(text) <= 300 else text[:297] + "..."
        print(f"mac: internal error: {type(exc).__name__}: {text} (set MAC_DEBUG=1 for the "
              "traceback)", file=sys.stderr)
        return 1


class _UsageError(Exception):
    """A command-line usage error (argparse's), reported in one line."""

    def __init__(self, message: str, command: str) -> None:
        super().__init__(message)
        self.command = command


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error raises :class:`_UsageError` (one line, exit 2) instead of
    printing the usage block."""

    def error(self, message: str):  # noqa: ANN201 (argparse's signature)
        raise _UsageError(message, self.prog.partition(" ")[2])


if __name__ == "__main__":
    sys.exit(main())
