"""Robustness campaigns (mac.campaign, ``mac campaign``): the draw, determinism whatever the
workers (process pool and a Dask LocalCluster), percentiles, worst-case reruns, the CLI."""
from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import EXAMPLES
from mac import campaign as C
from mac.cli import main
from mac.describe import load_system

UR5 = EXAMPLES / "ur5.yaml"
DURATION = 0.05    # s: 50 ticks per run keeps the fast tier fast
N = 8


@pytest.fixture(scope="module")
def ur5():
    return load_system(UR5)


@pytest.fixture(scope="module")
def pooled(ur5):
    """The reference campaign: 8 samples on a process pool of 2."""
    return C.run_campaign(ur5, N, 0.3, 11, workers=2, duration=DURATION)


def _runs(result):
    return [s.to_dict() for s in result.samples]


# ----------------------------------------------------------------------------- the draw

def test_generator_is_the_spawned_child():
    """Sample i's generator is SeedSequence(seed).spawn(n)[i]'s, whatever n."""
    for n in (6, 100):
        child = np.random.SeedSequence(3).spawn(n)[5]
        assert np.array_equal(np.random.default_rng(child).random(4), C._generator(3, 5).random(4))


def test_draw_is_deterministic_and_per_link(ur5):
    a, ea = C.draw_params(ur5, 0.3, 7, 4)
    b, eb = C.draw_params(ur5, 0.3, 7, 4)
    c, _ = C.draw_params(ur5, 0.3, 7, 5)
    nom = C.nominal_params(ur5)
    for k in ("mass", "com", "inertia"):
        assert np.array_equal(a["arm"][k], b["arm"][k])
        assert not np.array_equal(a["arm"][k], c["arm"][k]) or not np.any(nom["arm"][k])
        assert a["arm"][k].shape == nom["arm"][k].shape
    n = len(nom["arm"]["mass"])
    assert ea["arm"]["mass"].shape == (n,) and ea["arm"]["com"].shape == (n, 3)
    assert ea["arm"]["inertia"].shape == (n,)
    # independent per link: the links' errors differ
    assert len(set(np.round(ea["arm"]["mass"], 12))) == n
    assert np.allclose(a["arm"]["mass"], nom["arm"]["mass"] * (1 + ea["arm"]["mass"]), rtol=0, atol=1e-15)
    assert np.allclose(a["arm"]["inertia"], nom["arm"]["inertia"] * (1 + ea["arm"]["inertia"])[:, None, None])


@pytest.mark.parametrize("distribution", C.DISTRIBUTIONS)
def test_distribution_bounds(ur5, distribution):
    """Every relative error within +-E; uniform spreads to E, normal has sd E/3 (truncated at
    3 sigma: sd 0.9866 E/3)."""
    E = 0.3
    d = np.concatenate([np.concatenate([np.ravel(v) for v in C.draw_params(ur5, E, 1, i, distribution)[1]["arm"].values()])
                        for i in range(200)])
    assert np.all(np.abs(d) <= E)
    assert abs(d.mean()) < 0.02
    if distribution == "uniform":
        assert d.min() < -0.99 * E and d.max() > 0.99 * E
        assert abs(d.std() - E / np.sqrt(3)) < 0.01
    else:
        assert abs(d.std() - 0.9866 * E / 3) < 0.005
        assert np.mean(np.abs(d) > 2 * E / 3) < 0.06   # about 4.3 % beyond 2 sigma


def test_closed_chain_draws_the_object():
    sys2 = load_system(EXAMPLES / "two_planar3.yaml")
    p, e = C.draw_params(sys2, 0.2, 0, 0)
    nom = C.nominal_params(sys2)
    assert "object" in p and np.isclose(p["object"]["mass"], nom["object"]["mass"] * (1 + e["object"]["mass"]))
    assert np.shape(p["object"]["inertia"]) == (3, 3)
    assert set(p) == {a.name for a in sys2.arms} | {"object"}


@pytest.mark.parametrize("distribution", C.DISTRIBUTIONS)
def test_friction_draws(ur5, distribution):
    """Per joint, in [0, B] and [0, F], independently; drawn after the links, whose draws stay
    those of the campaign without friction."""
    plain, e_plain = C.draw_params(ur5, 0.3, 5, 2, distribution)
    p, e = C.draw_params(ur5, 0.3, 5, 2, distribution, viscous=2.0, coulomb=0.5)
    for k in ("mass", "com", "inertia"):
        assert np.array_equal(p["arm"][k], plain["arm"][k]) and np.array_equal(e["arm"][k], e_plain["arm"][k])
    assert "viscous" not in plain["arm"]
    v, f = p["arm"]["viscous"], p["arm"]["coulomb"]
    assert v.shape == f.shape == (6,) and len(set(v)) == 6
    assert np.all((0 <= v) & (v <= 2.0)) and np.all((0 <= f) & (f <= 0.5))
    assert np.array_equal(v, 2.0 * e["arm"]["viscous"])
    many = np.concatenate([C.draw_params(ur5, 0.3, 5, i, distribution, viscous=1.0)[0]["arm"]["viscous"]
                           for i in range(300)])
    # the fractions' means: 1/2 (uniform), E|z| / 3 of a standard normal truncated at +-3
    from scipy.stats import truncnorm

    mean = 0.5 if distribution == "uniform" else truncnorm(-3, 3).expect(abs) / 3  # 0.2637
    assert abs(many.mean() - mean) < 0.03  # 1800 draws: the standard error is about 0.007


def test_friction_error_draws_around_the_files_friction():
    """--friction-error E: every joint's b and fc are the file's x (1 + d), d within +-E, drawn
    after everything else (the links' draws stay the campaign's without it); refused with
    --viscous / --coulomb and on arms without arms[].friction."""
    system = load_system(EXAMPLES / "ur5_friction.yaml")
    b0, f0 = system.arms[0].friction
    plain, e_plain = C.draw_params(system, 0.3, 5, 2)
    p, e = C.draw_params(system, 0.3, 5, 2, friction_error=0.5)
    for k in ("mass", "com", "inertia"):
        assert np.array_equal(p["arm"][k], plain["arm"][k])
    for k, nominal in (("viscous", b0), ("coulomb", f0)):
        d = e["arm"][k]
        assert d.shape == (6,) and np.all(np.abs(d) <= 0.5) and len(set(d)) == 6
        assert np.array_equal(p["arm"][k], nominal * (1 + d))
    with pytest.raises(C.CampaignError, match="without --viscous and --coulomb"):
        C.run_campaign(system, 1, 0.0, friction_error=0.2, viscous=1.0)
    with pytest.raises(C.CampaignError, match="expected arms with arms"):
        C.run_campaign(load_system(EXAMPLES / "ur5.yaml"), 1, 0.0, friction_error=0.2)
    with pytest.raises(C.CampaignError, match=r"relative error in \[0, 1\)"):
        C.run_campaign(system, 1, 0.0, friction_error=1.5)


def test_unmodelled_friction_costs_tracking(ur5):
    """The same samples with joint friction the controller does not model: the error grows at
    every percentile without the LQ corrector, and the corrector still helps."""
    a = C.run_campaign(ur5, 4, 0.1, 3, workers=1, duration=0.5)
    b = C.run_campaign(ur5, 4, 0.1, 3, workers=1, duration=0.5, viscous=3.0, coulomb=1.0)
    for q in C.PERCENTILES:
        assert b.percentiles["nolq"]["position"][q] > a.percentiles["nolq"]["position"][q]
        assert b.percentiles["lq"]["position"][q] < b.percentiles["nolq"]["position"][q]
    assert "viscous friction up to 3" in b.table() and b.to_dict()["coulomb"] == 1.0
    assert all(s.metrics["lq"]["loop"] == "compiled" for s in b.samples)


# ----------------------------------------------------------------------------- campaigns

def test_no_corrector_runs_one_controller(ur5, pooled, tmp_path):
    """Without an LQ corrector (lq: null, as every direct law) the two columns are one
    controller: compiled once (no OUTDIR_nolq), run once per sample, and each sample's metrics
    are those the two-controller campaign measured for its own controller without LQ."""
    import dataclasses

    bare = dataclasses.replace(ur5, controller=dataclasses.replace(ur5.controller, lq=None))
    res = C.run_campaign(bare, N, 0.3, 11, workers=1, duration=DURATION, outdir=tmp_path / "c")
    assert res.one and not pooled.one and res.to_dict()["one_controller"] is True
    assert (tmp_path / "c").is_dir() and not (tmp_path / "c_nolq").exists()
    assert "one controller, run once per sample" in res.table()
    for s, ref in zip(res.samples, pooled.samples):
        assert s.metrics["lq"] == s.metrics["nolq"]
        for m in C.BASE_METRICS:
            assert s.metrics["lq"][m.key] == pytest.approx(ref.metrics["nolq"][m.key], rel=1e-12, abs=1e-15)


def test_one_and_two_workers_equal(ur5, pooled):
    one = C.run_campaign(ur5, N, 0.3, 11, workers=1, duration=DURATION)
    assert _runs(one) == _runs(pooled)
    assert one.percentiles == pooled.percentiles
    assert [s.index for s in pooled.samples] == list(range(N))
    other = C.run_campaign(ur5, 2, 0.3, 12, workers=1, duration=DURATION)
    assert _runs(other) != _runs(pooled)[:2]


def test_percentiles_and_worst_against_numpy(pooled):
    # the metrics are the law's: one UR5 has no relative error (leader_follower's own metric)
    assert [m.key for m in pooled.metrics] == [m for m, *_ in C.METRICS]
    assert all("relative" not in s.metrics[c] for s in pooled.samples for c in C.CONTROLLERS)
    for c in C.CONTROLLERS:
        for m, *_ in C.METRICS:
            p = pooled.percentiles[c][m]
            v = np.array([s.metrics[c][m] for s in pooled.samples], dtype=float)
            assert [p[q] for q in C.PERCENTILES] == list(np.percentile(v, C.PERCENTILES))
            assert p[100] == v.max()
            (w,) = [w for w in pooled.worst if w.metric == m and w.controller == c]
            assert w.index == int(np.argmax(v)) and w.value == v.max()
    # the LQ corrector reduces the median position error under +-30 % parameter errors
    assert pooled.percentiles["lq"]["position"][50] < pooled.percentiles["nolq"]["position"][50]
    assert not pooled.failed


def test_worst_case_rerun_reproduces_it(ur5, pooled):
    w = max((w for w in pooled.worst if w.metric == "position" and w.controller == "nolq"),
            key=lambda w: w.value)
    again = C.rerun(ur5, w.index, 0.3, 11, duration=DURATION)
    assert again.to_dict() == pooled.samples[w.index].to_dict()


def test_json_and_table(pooled, tmp_path):
    path = tmp_path / "c.json"
    pooled.to_json(path)
    doc = json.loads(path.read_text())
    assert doc["samples"] == N and len(doc["runs"]) == N and doc["seed"] == 11
    r = doc["runs"][3]
    assert r["index"] == 3 and set(r["metrics"]) == {"lq", "nolq"}
    assert np.allclose(r["params"]["arm"]["mass"], pooled.samples[3].params["arm"]["mass"], rtol=0, atol=0)
    assert doc["percentiles"]["lq"]["position"]["50"] == pooled.percentiles["lq"]["position"][50]
    text = pooled.table()
    for word in ("with LQ", "without LQ", "p50", "p90", "p99", "max", "position", "orientation",
                 "velocity", "torque", "worst"):
        assert word in text


def test_dask_local_cluster_equals_the_pool(ur5, pooled):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        on_dask = C.run_campaign(ur5, N, 0.3, 11, scheduler=client, duration=DURATION, chunk=3)
    assert _runs(on_dask) == _runs(pooled)
    assert on_dask.percentiles == pooled.percentiles


@pytest.mark.slow
def test_dask_worker_processes_equal_the_pool(ur5, pooled):
    """Two worker processes, reached by the scheduler's address (what --scheduler does)."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        on_dask = C.run_campaign(ur5, N, 0.3, 11, scheduler=cluster.scheduler_address, duration=DURATION)
    assert on_dask.scheduler == cluster.scheduler_address
    assert _runs(on_dask) == _runs(pooled)


@pytest.mark.slow
def test_normal_campaign_two_seconds(ur5):
    """A longer campaign of the default run (2 s, the move), normal errors: LQ helps at every
    percentile of the position error, and no run leaves the exact law."""
    r = C.run_campaign(ur5, 8, 0.3, 0, distribution="normal", workers=2)
    for q in C.PERCENTILES:
        assert r.percentiles["lq"]["position"][q] < r.percentiles["nolq"]["position"][q]
    assert not r.failed


# ----------------------------------------------------------------------------- CLI

@pytest.mark.parametrize("argv, option", [
    (["--samples", "0", "--param-error", "0.3"], "--samples"),
    (["--samples", "4", "--param-error", "1.0"], "--param-error"),
    (["--samples", "4", "--param-error", "nan"], "--param-error"),
    (["--samples", "4", "--param-error", "0.3", "--seed", "-1"], "--seed"),
    (["--samples", "4", "--param-error", "0.3", "--workers", "0"], "--workers"),
    (["--samples", "4", "--param-error", "0.3", "--duration", "0"], "--duration"),
    (["--samples", "4", "--param-error", "0.3", "--distribution", "cauchy"], "--distribution"),
    (["--samples", "4", "--param-error", "0.3", "--out", "/no/such/folder/x.json"], "--out"),
    (["--param-error", "0.3"], "--samples"),
    (["--samples", "4"], "--param-error"),
    (["--rerun", "-1", "--param-error", "0.3"], "--rerun"),
    (["--samples", "4", "--param-error", "0.3", "--viscous", "-1"], "--viscous"),
    (["--samples", "4", "--param-error", "0.3", "--coulomb", "inf"], "--coulomb"),
    pytest.param(["--samples", "4", "--param-error", "0.3", "--scheduler", "tcp://127.0.0.1:1"],
                 "--scheduler", marks=pytest.mark.slow),   # the client waits 10 s for it
])
def test_cli_bad_input_one_line_exit_2(ur5, capsys, argv, option):
    if option == "--scheduler":
        pytest.importorskip("distributed")
    assert main(["campaign", str(UR5), *argv, "--duration", "0.01"] if "--duration" not in argv
                else ["campaign", str(UR5), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and option in err and err.startswith("mac: error:")


def test_cli_campaign_and_rerun(ur5, capsys, tmp_path):
    out = tmp_path / "r.json"
    assert main(["campaign", str(UR5), "--samples", "2", "--param-error", "0.2", "--seed", "4",
                 "--duration", "0.02", "--workers", "1", "--quiet", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "with LQ" in text and "rerun one sample: mac campaign" in text and "loops/s" in text
    doc = json.loads(out.read_text())
    assert len(doc["runs"]) == 2
    assert main(["campaign", str(UR5), "--rerun", "1", "--param-error", "0.2", "--seed", "4",
                 "--duration", "0.02"]) == 0
    text = capsys.readouterr().out
    m = doc["runs"][1]["metrics"]["lq"]["position"]
    assert f"max position error {1e3 * m:.6g} mm" in text


def test_a_diverged_or_failed_run_is_counted_not_an_inf_percentile():
    """A run whose states leave the finite numbers keeps what it measured and says why it
    diverged (SimResult.diverged, the criterion of mac simulate); a loop that raises gives inf
    with its message. Neither enters the percentiles: the campaign counts them, with the
    first one's reason, and the percentiles are those of the samples that ran."""
    import types

    from mac.harness.loop import SimResult

    nan = float("nan")
    k = 3
    z = np.zeros((k, 3))
    q = np.zeros((k, 1))
    q[2] = nan
    diverged = SimResult(t=np.array([0.0, 1e-3, 2e-3]), q=q, qd=np.zeros((k, 1)), tau=np.array([[1.0], [1.0], [nan]]),
                         e=z, ed=z, status=np.array([0, 0, 4]), drift=np.zeros(k), internal=np.zeros((k, 0)),
                         position_rows=np.array([[0, 1, 2]]), y=z, yd=z)

    class Loop:
        def __init__(self, result=None, exc=None):
            self.result, self.exc = result, exc

        def run(self, params=None):
            if self.exc:
                raise self.exc
            return self.result

    sc = types.SimpleNamespace(system=None)
    m = C._run(None, sc, Loop(diverged), {})
    assert m["diverged"] == "the plant's states left the finite numbers at t = 0.002 s"
    assert m["status"] == 4 and m["loop"] == "compiled" and m["position"] == 0.0
    assert m["error"] == "diverged: the plant's states left the finite numbers at t = 0.002 s"  # the JSON's reason
    m = C._run(None, sc, Loop(exc=RuntimeError("fastsim: ny")), {})
    assert m["position"] == float("inf") and m["error"] == "RuntimeError: fastsim: ny"
    # three samples: one ran (1 mm), one diverged, one raised: the percentiles are the first's
    ran = {**{x.key: 0.0 for x in C.BASE_METRICS}, "position": 1e-3, "status": 0, "error": None, "diverged": None}
    gone = {**ran, "position": 5.0, "diverged": "the position error reached 5e+03 mm"}
    raised = {**C._failed(C.BASE_METRICS), "error": "RuntimeError: x"}
    samples = [C.SampleResult(i, {}, {}, {"lq": m, "nolq": m}) for i, m in enumerate((ran, gone, raised))]
    res = C.CampaignResult("s", samples, 0.1, 0, "uniform", 1.0, 1e-3, None)
    assert res.percentiles["lq"]["position"] == {q: 1e-3 for q in C.PERCENTILES}
    assert res.lost("lq") == [(1, "diverged: the position error reached 5e+03 mm"), (2, "RuntimeError: x")]
    assert res.failed == [1, 2]
    assert "2 of 3 samples with LQ diverged or failed, left out of the percentiles (first: sample 1, diverged:" in res.table()
    assert res.to_dict()["lost"]["nolq"][0] == {"index": 1, "why": "diverged: the position error reached 5e+03 mm"}


# ----------------------------------------------------------------------------- a run shorter than its plan

#: a planar3 arm moving 0.1 m along x with a velocity limit of 0.1 m/s from 0.5 s: the
#: quintic's peak rate is 15/8 D / T (s'(1/2) = 15/8), so T = 15/8 * 0.1 / 0.1 = 1.875 s and
#: the move ends at 2.375 s (as tests/test_planning.py's)
PLANNED_END = 0.5 + 15 / 8 * 0.1 / 0.1


def _planned(tmp_path, duration: float):
    import yaml

    doc = {"name": "planned", "task": {"orientation": "planar"}, "arms": [{"name": "arm", "dh": "planar3"}],
           "simulate": {"q0": [0.3, 0.5, 0.3], "move": [0.1, 0.0, 0.0], "duration": duration,
                        "plan": {"limits": {"velocity": [0.1, 1.0, 1.0]}, "start": 0.5}}}
    (tmp_path / "planned.yaml").write_text(yaml.safe_dump(doc))
    return tmp_path / "planned.yaml"


@pytest.mark.parametrize("file_duration, argv, key", [(3.0, ["--duration", "2"], "--duration"),
                                                      (2.0, [], "simulate.duration")])
def test_cli_refuses_a_run_shorter_than_its_planned_move(tmp_path, capsys, file_duration, argv, key):
    """As mac simulate does: --duration (or the file's simulate.duration) before the planned
    move's end (2.375 s, the closed form above) is one line naming the file, the option or key
    and that end, exit 2; no sample runs."""
    path = _planned(tmp_path, file_duration)
    assert main(["campaign", str(path), "--samples", "2", "--param-error", "0.1", "--workers", "1",
                 "--quiet", *argv]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert "\n" not in err and "Traceback" not in err, err
    assert err.startswith(f"mac: error: {path}: {key}: expected a run that lasts the planned move, at least "
                          "2.375 s (it starts at simulate.plan.start = 0.5 s and lasts 1.875 s"), err
    assert "closed loops" not in captured.out


def test_a_run_as_long_as_its_planned_move_is_not_refused(tmp_path):
    """--duration at the move's end (2.375 s) passes the check; 2.374 s does not."""
    system = load_system(_planned(tmp_path, 3.0))
    for duration, refused in ((PLANNED_END, False), (2.374, True)):
        prepared = C.prepare(system, duration=duration)
        _, packs = C._compile_both(prepared, None, lambda m: None)  # (compiled once, then cached)
        if refused:
            with pytest.raises(C.CampaignError) as err:
                C._check_run_length(prepared, packs["lq"], duration)
            assert err.value.option == "--duration" and "at least 2.375 s" in err.value.message
        else:
            C._check_run_length(prepared, packs["lq"], duration)
