"""A curved contact surface, ``environment[].surface.expression`` (Phi(x, y, z) of the tip's
world position, Phi > 0 in free space): the key and its refusals, the plants' contact force
against Phi's gradient by finite differences written out here in numpy, a plane written as an
expression against the plane's own contact, the hybrid law's exactness on the Pinocchio
contact plant, and examples/panda_curved.yaml on MuJoCo (the force applied on the hand)."""
from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml
from scipy.optimize import brentq

import mac
from mac.describe import DescribeError, system_from_dict
from mac.design import QuinticMove
from mac.harness.plants import ContactPlant, make_plant
from mac.harness.simulate import simulate

from conftest import EXAMPLES
from ref_zoh import error_system
from rk4_order import rk4_response

pin = pytest.importorskip("pinocchio")

Q0 = np.array([0, -0.3, 0, -2.2, 0, 1.9, 0.785])   # the example's start: panda_hand pointing down
K = 20000.0                                          # N/m, the example's stiffness
#: an ellipsoid whose Phi is not a distance, so that d = -Phi / |grad Phi| and its gradient's
#: Hessian term are exercised: semi-axes 0.4, 0.3, 0.25 m about (0.5, 0, ZC)
ELLIPSOID = "((x - 0.5)/0.4)**2 + (y/0.3)**2 + ((z - {zc!r})/0.25)**2 - 1"


def _phi_ellipsoid(p, zc):
    return ((p[0] - 0.5) / 0.4) ** 2 + (p[1] / 0.3) ** 2 + ((p[2] - zc) / 0.25) ** 2 - 1


def _fd_grad(f, p, h=1e-6):
    """Central differences of f at p (3,): error h^2 f''' / 6, about 1e-12 here (f''' <= 1e2)."""
    return np.array([(f(p + h * e) - f(p - h * e)) / (2 * h) for e in np.eye(3)])


def _doc(**over) -> dict:
    doc = yaml.safe_load((EXAMPLES / "panda_curved.yaml").read_text())
    doc.pop("simulate")
    doc.update(over)
    return doc


def _system(doc: dict, name: str = "curved"):
    doc = copy.deepcopy(doc)
    doc["name"] = name
    return system_from_dict(doc, EXAMPLES / f"{name}.yaml")


def _tip(q=Q0) -> np.ndarray:
    """panda_hand's origin at q from Pinocchio (the plain arm, no contact keys)."""
    doc = _doc()
    for k in ("environment", "sensors"):
        doc.pop(k)
    doc["task"].pop("force")
    return mac.build_model(_system(doc, "plain")).tip_pose(np.asarray(q, float))[:3, 3]


def _ellipsoid_doc(depth=0.5e-3) -> tuple[dict, float]:
    """The example with the ellipsoid placed so that d = -Phi / |grad Phi| = depth at the start."""
    p0 = _tip()
    d = lambda zc: -_phi_ellipsoid(p0, zc) / np.linalg.norm(_fd_grad(lambda p: _phi_ellipsoid(p, zc), p0))
    zc = brentq(lambda zc: d(zc) - depth, p0[2] - 0.3, p0[2] - 0.2)
    doc = _doc()
    doc["environment"][0]["surface"] = {"expression": ELLIPSOID.format(zc=float(zc))}
    return doc, zc


# ----------------------------------------------------------------------------- the file

def _set(**surface):
    return lambda d: d["environment"][0].update(surface=surface)


@pytest.mark.parametrize("change, key, words", [
    (_set(expression="sqrt(x**2 + "), "environment[0].surface.expression", "not an expression"),
    (_set(expression="x + yaw"), "environment[0].surface.expression", "unknown name 'yaw'"),
    (_set(expression="2*pi"), "environment[0].surface.expression", "is a constant"),
    (_set(expression=3), "environment[0].surface.expression", "(a string)"),
    (_set(expression="z - 0.5", point=[0, 0, 0]), "environment[0].surface.expression",
     "either expression or point and normal"),
    (_set(point=[0, 0, 0]), "environment[0].surface.normal", "missing: a plane needs point and normal"),
    (_set(expression="z - 0.5", held_by="arm"), "environment[0].surface.held_by", "fixed surface"),
    (lambda d: d["environment"][0].update(face={"size": [0.05, 0.04]}), "environment[0].face",
     "flat face on a curved surface"),
    # grad Phi = 2 (z - z0) e_z vanishes at the start tip z0 (Pinocchio's, to round-off)
    (lambda d: d["environment"][0].update(surface={"expression": f"(z - {float(_tip()[2])!r})**2"}),
     "environment[0].surface.expression", "grad Phi not zero"),
    (_set(expression="sqrt(x - 5)"), "environment[0].surface.expression", "real and finite"),
    # a wall x = 0.46: its normal has no z part, the force along z cannot be steered
    (_set(expression="0.47 - x"), "environment[0].surface.expression", "|n_z| >= 0.1"),
    # the row is the normal force k d: 000 eq. 21's weights and a turning axis are the plane's
    (lambda d: d["task"].update(weights={"z": [0.0, 2.0]}), "environment[0].surface.expression",
     "neither task.weights nor task.frame.fixed_to: tool"),
    (lambda d: d["task"].update(frame={"fixed_to": "tool"}), "environment[0].surface.expression",
     "neither task.weights nor task.frame.fixed_to: tool"),
])
def test_bad_curved_surfaces_are_refused_by_name(change, key, words):
    doc = _doc()
    doc["simulate"] = {"q0": Q0.tolist()}
    change(doc)
    with pytest.raises(DescribeError) as exc:
        _system(doc)
    msg = str(exc.value)
    assert f": {key}: " in msg and words in msg, msg
    assert "\n" not in msg


def test_the_cli_refuses_a_bad_expression_in_one_line(tmp_path, capsys):
    from mac.cli import main
    doc = _doc()
    doc["environment"][0]["surface"] = {"expression": "x +* y"}
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(doc))
    assert main(["compile", str(f), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "environment[0].surface.expression" in err[0] and "bad.yaml" in err[0], err


def test_files_with_planes_keep_their_digest():
    """The new key enters the digest only where present (the goldens' systems stay the same)."""
    s = mac.load_system(EXAMPLES / "ur5_hybrid.yaml")
    assert s.contact("arm").expression is None
    doc = yaml.safe_load((EXAMPLES / "ur5_hybrid.yaml").read_text())
    doc["environment"][0]["surface"]["expression"] = None
    assert system_from_dict(doc, EXAMPLES / "ur5_hybrid.yaml").digest == s.digest


# ----------------------------------------------------------------------------- the plants' force

def test_the_plants_force_is_phis_normal_times_the_spring_damper():
    """ContactPlant on the ellipsoid at states around the start: the force on the hand is
    n max(0, k d + b d') with n = grad Phi / |grad Phi| and d = -Phi / |grad Phi| from central
    differences of Phi written here, d' = grad d . v by central differences of that d along
    Pinocchio's tip velocity.  Differences of step h err by h^2 f''' / 6 (1e-12 in grad Phi,
    1e-8 relative in grad d with h = 1e-5 on the nested differences), so 1e-7 of the force."""
    doc, zc = _ellipsoid_doc()
    s = _system(doc)
    plant = ContactPlant(s)
    phi = lambda p: _phi_ellipsoid(p, zc)
    d_of = lambda p: -phi(p) / np.linalg.norm(_fd_grad(phi, p))
    rng = np.random.default_rng(3)
    seen = 0
    for _ in range(6):
        q, qd = Q0 + rng.uniform(-2e-3, 2e-3, 7), rng.uniform(-0.2, 0.2, 7)
        f, spring, p, J, d, dd = plant.contact_force(0, q, qd)
        a = plant.arms[0]
        pin.forwardKinematics(a.model, a.data, a.pin_q(q), qd)
        v = a.world.rotation @ pin.getFrameVelocity(a.model, a.data, a.tool_frame, pin.LOCAL_WORLD_ALIGNED).linear
        g = _fd_grad(phi, p)
        n = g / np.linalg.norm(g)
        d_ref, dd_ref = d_of(p), _fd_grad(d_of, p, 1e-5) @ v
        assert d == pytest.approx(d_ref, abs=1e-12)
        assert dd == pytest.approx(dd_ref, abs=1e-8 * max(1.0, abs(dd_ref)))
        fn = max(0.0, K * d_ref + 30.0 * dd_ref) if d_ref > 0 else 0.0
        assert np.abs(f - fn * n).max() <= 1e-7 * max(fn, 1.0), (f, fn * n)
        assert spring == pytest.approx(K * max(d_ref, 0.0), abs=1e-7)
        # the sensor at panda_hand (the tip) reads that force and no moment
        w = plant.wrench(q, qd)
        assert np.abs(w[:3] - f).max() < 1e-12 and np.abs(w[3:]).max() < 1e-9
        seen += fn > 0
    assert seen >= 3  # most of the states press (d around 0.5 mm)


def test_a_plane_written_as_an_expression_is_the_plane():
    """Phi = n . (p - point) for a tilted plane: d = -Phi / |grad Phi| = (point - p) . n, so the
    curved contact's force and the sensor's wrench are the plane's (to round-off, 1e-9 N at 10 N
    through Phi's differently ordered sums); the force row is then k d, the plane's n_z k d / n_z."""
    p0 = _tip()
    n = np.array([0.2, -0.1, 1.0])
    point = p0 + 0.5e-3 * n / np.linalg.norm(n)
    plane = _doc()
    plane["environment"][0]["surface"] = {"point": point.tolist(), "normal": n.tolist()}
    curved = _doc()
    curved["environment"][0]["surface"] = {
        "expression": " + ".join(f"{float(n[i])!r}*({v} - {float(point[i])!r})" for i, v in enumerate("xyz"))}
    pp, pc = ContactPlant(_system(plane, "pl")), ContactPlant(_system(curved, "cu"))
    rng = np.random.default_rng(5)
    nz = n[2] / np.linalg.norm(n)
    for _ in range(4):
        q, qd = Q0 + rng.uniform(-1e-3, 1e-3, 7), rng.uniform(-0.1, 0.1, 7)
        assert np.abs(pp.wrench(q, qd) - pc.wrench(q, qd)).max() < 1e-9
        yp, ydp = pp.measure(q, qd)
        yc, ydc = pc.measure(q, qd)
        assert yc[2] * nz == pytest.approx(yp[2], abs=1e-9) and ydc[2] * nz == pytest.approx(ydp[2], abs=1e-9)
        assert np.abs(np.delete(yc - yp, 2)).max() < 1e-14


def test_the_laws_model_wrench_is_the_plants():
    """The controller's contact model (mac.laws.hybrid.model_wrench, CasADi from Phi) against the
    plant's wrench (numpy from SymPy's derivatives) on the ellipsoid: one definition, two
    writings, equal to round-off (1e-9 N at 10 N)."""
    import casadi as ca
    from mac.laws.hybrid.law import model_wrench

    doc, _ = _ellipsoid_doc()
    s = _system(doc)
    m = mac.build_model(s)
    W = ca.Function("W", [m.sym.q, m.sym.qd], [model_wrench(s, m)])
    plant = ContactPlant(s)
    rng = np.random.default_rng(11)
    for _ in range(4):
        q, qd = Q0 + rng.uniform(-2e-3, 2e-3, 7), rng.uniform(-0.2, 0.2, 7)
        assert np.abs(np.asarray(W(q, qd)).ravel() - plant.wrench(q, qd)).max() < 1e-9


def test_the_plant_refuses_a_plane_override_on_a_curved_surface():
    s = _system(_doc())
    with pytest.raises(ValueError, match="point and normal apply to a plane"):
        ContactPlant(s, environment={"arm": {"normal": [0, 0, 1]}})


# ----------------------------------------------------------------------------- the law

@pytest.fixture(scope="module")
def ellipsoid(tmp_path_factory):
    doc, _ = _ellipsoid_doc()
    doc["controller"]["lq"] = None
    s = _system(doc, "ellipsoid")
    return s, mac.compile(s, tmp_path_factory.mktemp("ellipsoid"), log=lambda m: None)


def test_errors_on_the_ellipsoid_follow_the_designed_response(ellipsoid):
    """Exact plant and stiffness, the controller at every RK4 stage, pressing on the ellipsoid
    from the start: the normal force's error (k d with d = -Phi / |grad Phi|) and the pose
    errors follow e'' + k2 e' + k1 e = 0 from their initial offsets as RK4 at 1 ms integrates
    it (rk4_response); what is left is round-off, one rounding per step of states up to pi
    over N = 1000 steps, N eps pi / |e0| for the pose and N eps k (1 m) / |e0| for the force."""
    s, ctrl = ellipsoid
    plant = make_plant(s)
    y0 = plant.measure(Q0, np.zeros(7))[0]
    assert y0[2] == pytest.approx(K * 0.5e-3, rel=1e-9)   # the start's 10 N
    delta = np.array([0.01, -0.008, 3.0, 0.02, -0.015, 0.01])  # m, N, rad
    yd = y0 + delta
    r = simulate(ctrl, s, QuinticMove(yd, yd, 0, 1), Q0, duration=1.0, dt=1e-3, rate=None)
    rk4 = np.array([rk4_response(error_system(s), [-d, 0.0], 1e-3, r.t) for d in delta]).T
    off = np.abs(r.e - rk4).max(axis=0) / np.abs(delta)
    bound = 1000 * np.finfo(float).eps * np.where(np.arange(6) == 2, K, np.pi) / np.abs(delta)
    assert np.all(off < bound), (off, bound)
    assert set(r.status.tolist()) == {0}
    assert r.wrench[:, 2].min() > 1.0      # pressing all along (the normal is within 10 deg of z)


# ----------------------------------------------------------------------------- MuJoCo

def test_mujocos_applied_force_and_output_are_the_plants():
    """MuJoCo's arm (rebuilt from the description, no Pinocchio) with the curved surface's force
    applied on the hand: at the same state its sensor reads what the Pinocchio contact plant
    computes (the force from Phi at MuJoCo's tip), and its y, y' (the force row k d) are the
    plant's; both are forward kinematics of one chain in double precision, a few hundred
    roundings of values up to 1 m (1e-13 m), so 1e-10 in the pose and k 1e-10 (2e-6 N) in forces."""
    pytest.importorskip("mujoco")
    from mac.harness.mujoco_plant import MujocoPlant

    doc, _ = _ellipsoid_doc()
    s = _system(doc)
    rng = np.random.default_rng(7)
    q, qd = Q0 + rng.uniform(-1e-3, 1e-3, 7), rng.uniform(-0.2, 0.2, 7)
    mj = MujocoPlant(s, 1e-3)
    mj.reset(q, qd)
    mj.apply_contact()
    mj.mj.mj_forward(mj.model, mj.data)
    plant = ContactPlant(s)
    w = plant.wrench(q, qd)
    assert w[2] > 5.0
    assert np.abs(mj.sensors() - w).max() < 2e-6, (mj.sensors(), w)
    y_mj, yd_mj = mj.output()
    y, yd = plant.measure(q, qd)
    scale = np.where(np.arange(6) == 2, K, 1.0)
    assert np.all(np.abs(y_mj - y) < 1e-10 * scale) and np.all(np.abs(yd_mj - yd) < 1e-10 * scale)


def test_the_panda_on_the_sphere_on_mujoco_and_pinocchio(tmp_path):
    """examples/panda_curved.yaml: 10 N on the sphere while sliding 9 cm across its top, on
    the Pinocchio contact plant and on MuJoCo.  MuJoCo holds the applied force over its step
    (a zero-order hold), so its distance from the Pinocchio run is first order in dt: halving
    dt halves it (ratio 0.5 up to the O(dt^2) terms, measured 0.50; 0.4 to 0.6 allowed), and
    both runs track: the force within 0.05 N and the position within 10 um (the header's
    figures, 1.7e-2 N and 5.4e-6 m, the sampled loop's at 1 kHz)."""
    pytest.importorskip("mujoco")
    from mac.harness.mujoco_plant import simulate_mujoco
    from mac.harness.simulate import scenario_reference

    s = mac.load_system(EXAMPLES / "panda_curved.yaml")
    ctrl = mac.compile(s, tmp_path / "pc", log=lambda m: None)
    q0 = s.simulation.q0
    ref = scenario_reference(s, q0)
    pin_ = simulate(ctrl, s, ref, q0, duration=3.0, dt=1e-3, rate=1000.0)
    gaps = []
    for dt in (1e-3, 5e-4):
        mj = simulate_mujoco(ctrl, s, ref, q0, duration=3.0, dt=dt)
        assert set(mj.status.tolist()) == {0}
        assert mj.max_force_error() < 0.05 and mj.max_position_error() < 1e-5
        gaps.append(np.abs(mj.y[:, 2] - pin_.y[:, 2]).max())
    assert 0.4 < gaps[1] / gaps[0] < 0.6, gaps
    assert pin_.max_force_error() < 0.05 and pin_.max_position_error() < 1e-5
    assert pin_.wrench[:, 2].min() > 9.0       # in contact and pressing all along


def test_a_leader_follower_pair_on_a_curved_surface_is_refused():
    """The curved contact is the free arms' hybrid law's: a leader/follower pair keeps planes."""
    doc = yaml.safe_load((EXAMPLES / "two_ur5_lf_push.yaml").read_text())
    doc["environment"][0]["surface"] = {"expression": "0.1 - y"}
    with pytest.raises(DescribeError) as exc:
        _system(doc, "lf_curved")
    msg = str(exc.value)
    assert ": environment[0].surface.expression: " in msg and "free arms' hybrid law" in msg, msg


def test_a_surface_not_real_where_the_tip_can_be_is_refused_at_compile(tmp_path):
    """A cap z = zc + sqrt(R^2 - (x - a)^2 - y^2) is real only above its disc: the compile's
    random joint states take the tip beyond it, where the force row is NaN; refused at the key
    (not by the engine's rank test), the sphere's distance form being the one to write."""
    doc = _doc()
    doc["environment"][0]["surface"] = {"expression": "z - 0.208928 - sqrt(0.09 - (x - 0.5)**2 - y**2)"}
    with pytest.raises(DescribeError) as exc:
        mac.compile(_system(doc, "cap"), tmp_path / "cap", log=lambda m: None)
    msg = str(exc.value)
    assert ": environment[0].surface.expression: " in msg and "real and finite" in msg and "\n" not in msg, msg


def test_mujoco_refuses_joint_torques_on_a_curved_surface(tmp_path, capsys):
    """`mac simulate --plant mujoco` of the Panda on its sphere with the wrench from joint
    torques: MuJoCo's plant applies a curved surface's force outside its constraints, so its
    constraint torques would not carry it; refused at the key in one line, exit 2, nothing
    written."""
    pytest.importorskip("mujoco")
    from mac.cli import main

    doc = yaml.safe_load((EXAMPLES / "panda_curved.yaml").read_text())
    doc.pop("sensors")
    doc["environment"][0]["force_from"] = "joint_torques"
    p = tmp_path / "cjt.yaml"
    p.write_text(yaml.safe_dump(doc))
    rc = main(["simulate", str(p), "--plant", "mujoco", "-o", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "\n" not in err, err
    assert f"{p}: environment[0].force_from: sensor on a curved surface" in err, err
    assert not (tmp_path / "o").exists()
