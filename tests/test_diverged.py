"""A run that diverged fails `mac simulate` (exit 1, whatever the status bits): the plant's
states or the output error left the finite numbers, or a position error grew beyond the move
itself (issue 26: a flexible UR5 at a 1 % error ended 256 mm off with exit 0)."""
from __future__ import annotations

import numpy as np
import pytest

from mac.cli import main
from mac.harness.loop import DIVERGED_FLOOR, SimResult

from conftest import EXAMPLES


def _result(e: np.ndarray, yd: np.ndarray, q: np.ndarray | None = None) -> SimResult:
    """A run of one 3-D position output sampled at 1 ms."""
    k = len(e)
    z = np.zeros((k, 1))
    return SimResult(t=1e-3 * np.arange(k), q=z if q is None else q, qd=z, tau=z, e=e, ed=np.zeros_like(e),
                     status=np.zeros(k, dtype=int), drift=np.zeros(k), internal=np.zeros((k, 0)),
                     position_rows=np.array([[0, 1, 2]]), y=yd + e, yd=yd)


def test_the_move_itself_is_the_bound():
    """The bound is the error at the start plus the reference's farthest travel from its start
    plus the floor: a 5 cm move started 2 mm off may err by 2 + 50 + 20 mm at most."""
    k = 101
    s = np.linspace(0, 1, k)[:, None]
    yd = np.c_[0.05 * s, 0 * s, 0 * s]                          # 50 mm along x
    lag = np.c_[-0.002 - 0.05 * s * (1 - s), 0 * s, 0 * s]     # starts 2 mm off, lags 12.5 mm mid-way
    assert _result(lag, yd).diverged() is None
    limit = 0.002 + 0.05 + DIVERGED_FLOOR
    over = lag.copy()
    over[60, 1] = np.sqrt((limit + 1e-6) ** 2 - over[60, 0] ** 2)  # |e| just past the limit at t = 60 ms
    why = _result(over, yd).diverged()
    assert why is not None and "t = 0.06 s" in why and "2 mm at the start + 50 mm" in why
    over[60, 1] = np.sqrt((limit - 1e-6) ** 2 - over[60, 0] ** 2)
    assert _result(over, yd).diverged() is None
    # holding still: only the floor
    still = np.zeros((k, 3))
    drift = np.c_[0.9 * DIVERGED_FLOOR * s, 0 * s, 0 * s]
    assert _result(drift, still).diverged() is None
    assert "beyond the move itself" in _result(1.2 * drift / 0.9, still).diverged()


def test_states_that_leave_the_finite_numbers_diverged():
    k = 50
    q = np.zeros((k, 1))
    q[30:] = np.nan
    why = _result(np.zeros((k, 3)), np.zeros((k, 3)), q=q).diverged()
    assert why == "the plant's states left the finite numbers at t = 0.03 s"
    e = np.zeros((k, 3))
    e[40, 2] = np.inf
    assert _result(e, np.zeros((k, 3))).diverged() == "the output error left the finite numbers at t = 0.04 s"


@pytest.mark.slow
def test_a_flexible_ur5_one_percent_light_fails_the_run(tmp_path, capsys):
    """The exact flexible-joint law on a plant 1 % lighter than its model (issue 26: 256 mm off,
    exit 0 before): every tick returns 0, and the run still fails, even with --allow-singular,
    in one line on stderr."""
    rc = main(["simulate", str(EXAMPLES / "ur5_flexible.yaml"), "--perturbation=-0.01", "--allow-singular",
               "-o", str(tmp_path / "out")])
    out, err = capsys.readouterr()
    assert rc == 1
    assert "status: 0 on all" in out
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mac: the closed loop diverged: the position error reached")
    assert lines[0].endswith("; exit 1")


class _Blowup:
    """A controller that commands 1e200 N m on every joint: the plant leaves the finite numbers."""
    nmeas, ns, hold_compensation, last_status, state = 0, 0, False, 0, None

    def __init__(self, nq: int):
        self.nq, self.nx, self.relative_degree = nq, 2 * nq, (2,) * 6

    def reset(self):
        pass

    def step_x(self, t, x, ref, *meas):
        return np.full(self.nq, 1e200)


def test_the_python_loop_ends_a_run_whose_plant_left_the_finite_numbers():
    """The run stops at the first non-finite state with one row of NaN at that time, instead
    of measuring a NaN state (which raised LinAlgError: an internal error, not a verdict)."""
    import mac
    from mac.harness.loop import simulate
    from mac.harness.simulate import scenario_reference

    system = mac.load_system(EXAMPLES / "ur5.yaml")
    q0 = np.array([0.3, -1.2, 1.5, -1.4, -1.57, 0.2])
    r = simulate(_Blowup(6), system, scenario_reference(system, q0, 2), q0, duration=0.5, dt=1e-3)
    assert len(r.t) < 501 and np.isnan(r.q[-1]).all() and np.all(np.isfinite(r.q[:-1]))
    assert r.diverged() == f"the plant's states left the finite numbers at t = {r.t[-1]:.4g} s"
