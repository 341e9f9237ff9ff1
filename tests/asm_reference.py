"""A numpy reference of one tick of the adaptive sliding mode (seed 003, eq. 35-43;
mac.laws.adaptive_sliding_mode's docstring for the mapping), written out from the paper's
equations with Pinocchio for the arms (crba, rnea, frame Jacobians and classical accelerations
through mac.harness.reference.PinocchioArm, and ``pin.computeJointTorqueRegressor`` /
``pin.bodyRegressor`` for 003's Y1): no CasADi function of mac's law or model is called.

Two examples, their surfaces written out below by hand:

- examples/two_planar3_circle_adaptive.yaml (planar, so the generalized velocity is the object
  twist nu = [v_x, v_y, w_z] at the object origin, world axes): the surface Phi = sqrt(x^2 +
  y^2) - 1 and coordinates r_p = [-sqrt(x^2 + y^2) atan2(y, x), yaw] with their gradients and
  Hessians (:func:`surface_coordinates`);
- examples/two_puma560_slide_adaptive.yaml (space, nu = [v_o; w], the object origin's velocity
  and the angular velocity, world axes): the table Phi = -(c_z + h) at the contact point
  c = p + R point, or any plane linear in c (a tilted table in the tests), coordinates
  r_p = [c_x, c_y, yaw, pitch, roll] (ZYX, R = Rz Ry Rx), with their rates through the ZYX
  rate matrix (:func:`table_coordinates`).

003 writes its law for six-DOF arms and a spatial object (eq. 24-43); nothing in it is planar:
the planar case keeps the rows x, y, w_z of every twist and wrench (``PLANE``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from mac.harness.reference import PinocchioArm

PLANE = [0, 1, 5]  # the in-plane rows of [v; w]
SPACE = [0, 1, 2, 3, 4, 5]


def skew(r):
    return np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])


def surface_coordinates(p, yaw):
    """r = [Phi; r_p1; r_p2] of the example at the object pose (x, y, yaw) (its contact point is
    the origin), the gradient J (3, 3) in (x, y, yaw) and the Hessians H (3, 3, 3)."""
    x, y = p[0], p[1]
    rho = np.hypot(x, y)
    th = np.arctan2(y, x)
    d_rho = np.array([x, y]) / rho
    d_th = np.array([-y, x]) / rho ** 2
    H_rho = np.array([[y * y, -x * y], [-x * y, x * x]]) / rho ** 3
    H_th = np.array([[2 * x * y, y * y - x * x], [y * y - x * x, -2 * x * y]]) / rho ** 4
    r = np.array([rho - 1, -rho * th, yaw])
    J = np.zeros((3, 3))
    J[0, :2] = d_rho
    J[1, :2] = -(th * d_rho + rho * d_th)
    J[2, 2] = 1.0
    H = np.zeros((3, 3, 3))
    H[0, :2, :2] = H_rho
    H[1, :2, :2] = -(th * H_rho + np.outer(d_th, d_rho) + np.outer(d_rho, d_th) + rho * H_th)
    return r, J, H


def zyx_angles(R):
    """(yaw, pitch, roll) with R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return np.array([np.arctan2(R[1, 0], R[0, 0]), np.arctan2(-R[2, 0], np.hypot(R[0, 0], R[1, 0])),
                     np.arctan2(R[2, 1], R[2, 2])])


def zyx_rate(e):
    """E (3, 3) with w = E [yaw', pitch', roll'] (world axes): w = yaw' e_z + pitch' Rz e_y +
    roll' Rz Ry e_x, and its partial derivatives in yaw and pitch."""
    a, b = e[0], e[1]
    ca_, sa, cb, sb = np.cos(a), np.sin(a), np.cos(b), np.sin(b)
    E = np.array([[0, -sa, ca_ * cb], [0, ca_, sa * cb], [1, 0, -sb]])
    dEa = np.array([[0, -ca_, -sa * cb], [0, -sa, ca_ * cb], [0, 0, 0]])
    dEb = np.array([[0, 0, -ca_ * sb], [0, 0, -sa * sb], [0, 0, -cb]])
    return E, dEa, dEb


def table_coordinates(p, R, w, point, grad, offset):
    """r = [Phi; c_x, c_y, yaw, pitch, roll] of a plane Phi = grad . c + offset under the
    contact point c = p + R point (the table z = -h: grad = [0, 0, -1], offset = -h, so f_n > 0
    presses down), J_r = dr/dnu (6, 6) for nu = [v_o; w] (world axes, origin velocity) and its
    time derivative J_r' at the angular velocity w (rad/s).

    c' = v_o + w x a = [I, -[a]x] nu with a = R point, so d/dt [I, -[a]x] = [0, -[w x a]x];
    the angles' rates are E^-1 w, d/dt E^-1 = -E^-1 E' E^-1 with E' from the angles' rates.
    """
    grad = np.asarray(grad, float)
    a = R @ np.asarray(point, float)
    c = p + a
    e = zyx_angles(R)
    E, dEa, dEb = zyx_rate(e)
    Ei = np.linalg.inv(E)
    ed = Ei @ w
    Ei_dot = -Ei @ (dEa * ed[0] + dEb * ed[1]) @ Ei
    dc = np.hstack([np.eye(3), -skew(a)])
    dc_dot = np.hstack([np.zeros((3, 3)), -skew(np.cross(w, a))])
    ang = np.hstack([np.zeros((3, 3)), Ei])
    ang_dot = np.hstack([np.zeros((3, 3)), Ei_dot])
    r = np.r_[grad @ c + offset, c[0], c[1], e]
    J_r = np.vstack([grad @ dc, dc[0], dc[1], ang])
    J_r_dot = np.vstack([grad @ dc_dot, dc_dot[0], dc_dot[1], ang_dot])
    return r, J_r, J_r_dot


def plane_of(surface: str):
    """(grad, offset) of a surface expression linear in the contact point's x, y, z alone
    (sympy's own reading of the text, not mac's parser); None otherwise."""
    import sympy

    x, y, z = sympy.symbols("x y z")
    expr = sympy.expand(sympy.sympify(surface))
    if not expr.free_symbols <= {x, y, z} or sympy.Poly(expr, x, y, z).total_degree() > 1:
        return None
    grad = [float(expr.coeff(v)) for v in (x, y, z)]
    return np.array(grad), float(expr.subs({x: 0, y: 0, z: 0}))


@dataclass
class Tick:
    tau: np.ndarray
    state_next: np.ndarray
    sigma: np.ndarray
    T: np.ndarray
    s: np.ndarray
    sigma_mag: np.ndarray  # the magnitudes of sigma's terms, |Y1|' |L| s_mag (its round-off's scale)
    scale: float      # sum of the magnitudes that make up T (the round-off's scale, N / N m)
    kappa: float      # the largest 2-norm condition number of the systems solved


class Reference:
    """One tick of 003's law for `system` (the example), in numpy and Pinocchio."""

    def __init__(self, system):
        self.system = system
        self.arms = [PinocchioArm(a, system.gravity) for a in system.arms]
        self.slices, start = [], 0
        for a in system.arms:
            self.slices.append(slice(start, start + a.nq))
            start += a.nq
        obj = system.object
        self.obj_inertia = pin.Inertia(obj.mass, np.asarray(obj.com, float), np.asarray(obj.inertia, float))
        # 003's alpha: every link's 10 parameters (Pinocchio's own, as it holds the bodies),
        # arms in file order, then the object's
        self.alpha = np.concatenate(
            [np.concatenate([arm.model.inertias[j].toDynamicParameters() for j in range(1, arm.model.njoints)])
             for arm in self.arms] + [self.obj_inertia.toDynamicParameters()])
        self.g = np.asarray(system.gravity, float)
        self.planar = system.task.orientation == "planar"
        self.rows = PLANE if self.planar else SPACE
        self.P = np.eye(6)[self.rows]
        c = system.object.constraint
        if self.planar:
            ok = (c.surface.replace(" ", "") == "sqrt(x**2+y**2)-1" and len(c.coordinates) == 2)
        else:
            # a plane in the contact point (two_puma560_slide_adaptive.yaml's table, or a tilted
            # one), coordinates x, y and the angles
            self.plane = plane_of(c.surface)
            ok = self.plane is not None and tuple(c.coordinates) == ("x", "y", "yaw", "pitch", "roll")
        if not ok:
            raise ValueError(f"asm_reference: no hand-written coordinates for the surface {c.surface!r}, {c.coordinates}")
        self.point = np.asarray(c.point, float)

    def coordinates(self, kin):
        """(r, J_r, J_r') of the example's surface at the kinematics `kin`."""
        if self.planar:
            r, J_r, H = surface_coordinates(kin["p"], kin["yaw"])
            return r, J_r, np.stack([H[i] @ kin["nu"] for i in range(3)])  # (planar: pose' = nu)
        return table_coordinates(kin["p"], kin["R"], kin["w"], self.point, *self.plane)

    # ------------------------------------------------------------------ the closed chain
    def kinematics(self, q, qd):
        """Object pose and twist through arm 0, every arm's P J_i, P X_i, drift (000, 002 eq. 6)."""
        P = self.P
        sys = self.system
        out = []
        for arm, s in zip(self.arms, self.slices):
            T = arm.tip_pose(q[s])
            J, drift = arm.jacobian(q[s], qd[s])
            out.append((T, J, drift))
        T0, J0, _ = out[0]
        To = T0 @ np.linalg.inv(sys.object.grasps[sys.arms[0].name])
        R, p = To[:3, :3], To[:3, 3]
        V0 = J0 @ qd[self.slices[0]]
        w = V0[3:]
        v_o = V0[:3] + np.cross(w, p - T0[:3, 3])
        nu = P @ np.r_[v_o, w]
        arms = []
        for (T, J, drift) in out:
            r = T[:3, 3] - p
            X = np.block([[np.eye(3), -skew(r)], [np.zeros((3, 3)), np.eye(3)]])
            arms.append(dict(PJ=P @ J, PX=P @ X @ P.T, r=r, drift=drift))
        return dict(R=R, p=p, w=w, v_o=v_o, nu=nu, yaw=np.arctan2(R[1, 0], R[0, 0]), arms=arms)

    def dd0(self, kin, arm, w, drift):
        """theta_i'' at nu' = 0: (P J_i)^-1 P ([w x (w x r_i); 0] - drift_i)."""
        P = self.P
        return np.linalg.solve(arm["PJ"], P @ (np.r_[np.cross(w, np.cross(w, arm["r"])), 0, 0, 0] - drift))

    def object_wrench_regressor(self, R, v_o, w, a6):
        """[force; moment about the origin] (world axes, the rows kept) of the object moving with
        (v_o, w) and classical acceleration a6 = [a_o; alpha], gravity included, as a (3, 10)
        regressor of its parameters (pin.bodyRegressor in the body frame)."""
        vb = pin.Motion(R.T @ v_o, R.T @ w)
        ab = pin.Motion(R.T @ (a6[:3] - self.g - np.cross(w, v_o)), R.T @ a6[3:])
        Yb = pin.bodyRegressor(vb, ab)
        Rb = np.block([[R, np.zeros((3, 3))], [np.zeros((3, 3)), R]])
        return (Rb @ Yb)[self.rows]

    def E_regressor(self, q, u, kin):
        """The regressor (3, 70) of 003's E = B_o X_o' + G_o at the joint rates u (theta fixed):
        sum_i J_theta_i' Y_i(theta_i, u_i, dd0_i(u)) + the object's at w(u), a = 0."""
        a0, s0 = self.arms[0], self.slices[0]
        J0, _ = a0.jacobian(q[s0], u[s0])
        V0 = J0 @ u[s0]
        w = V0[3:]
        v_o = V0[:3] + np.cross(w, kin["p"] - a0.tip_pose(q[s0])[:3, 3])
        cols = []
        for arm, s, ka in zip(self.arms, self.slices, kin["arms"]):
            _, drift = arm.jacobian(q[s], u[s])
            dd0 = self.dd0(kin, ka, w, drift)
            Jth = np.linalg.solve(ka["PJ"], ka["PX"])
            Yi = pin.computeJointTorqueRegressor(arm.model, arm.data, arm.pin_q(q[s]), u[s], dd0)
            cols.append(Jth.T @ Yi)
        cols.append(self.object_wrench_regressor(kin["R"], v_o, w, np.zeros(6)))
        return np.hstack(cols)

    def Da_regressor(self, q, a, kin):
        """The regressor of D a (003's D_o a): sum_i J_theta_i' Y_i(theta_i, 0, J_theta_i a) less
        gravity, and the object's at rest with classical acceleration a."""
        cols = []
        for arm, s, ka in zip(self.arms, self.slices, kin["arms"]):
            Jth = np.linalg.solve(ka["PJ"], ka["PX"])
            pq, z = arm.pin_q(q[s]), np.zeros(len(a))
            Y = (pin.computeJointTorqueRegressor(arm.model, arm.data, pq, z, Jth @ a)
                 - pin.computeJointTorqueRegressor(arm.model, arm.data, pq, z, z))
            cols.append(Jth.T @ Y)
        P = self.P
        R = kin["R"]
        cols.append(self.object_wrench_regressor(R, np.zeros(3), np.zeros(3), P.T @ a)
                    - self.object_wrench_regressor(R, np.zeros(3), np.zeros(3), np.zeros(6)))
        return np.hstack(cols)

    def Y1(self, q, qd, a, v, kin):
        """003's Y1 (eq. 37) with Y1 alpha = D a + C(nu) v + G: C(nu) v the polarization of the
        rates' quadratic form E - G (mac.regressor's docstring): Q(qd, J_theta v) =
        [E(qd + J_theta v) - E(qd - J_theta v)] / 4, exact for a quadratic form."""
        dq = np.concatenate([np.linalg.solve(ka["PJ"], ka["PX"]) @ v for ka in kin["arms"]])
        G = self.E_regressor(q, np.zeros_like(qd), kin)
        Cv = (self.E_regressor(q, qd + dq, kin) - self.E_regressor(q, qd - dq, kin)) / 4
        return self.Da_regressor(q, a, kin) + Cv + G

    def D_E(self, q, qd, kin):
        """003's D_o and B_o X_o' + G_o (eq. 24) from Pinocchio's crba and nle (not the regressor):
        sum_i J_theta_i' M_i J_theta_i + Mo, sum_i J_theta_i' (M_i dd0_i + nle_i) + bo."""
        P = self.P
        R = kin["R"]
        Mb = self.obj_inertia.matrix()
        Rb = np.block([[R, np.zeros((3, 3))], [np.zeros((3, 3)), R]])
        Mo = P @ Rb @ Mb @ Rb.T @ P.T
        vb = np.r_[R.T @ kin["v_o"], R.T @ kin["w"]]
        ab = np.r_[R.T @ (-self.g - np.cross(kin["w"], kin["v_o"])), 0, 0, 0]
        h = Mb @ vb
        fb = Mb @ ab + np.r_[np.cross(vb[3:], h[:3]), np.cross(vb[3:], h[3:]) + np.cross(vb[:3], h[:3])]
        bo = P @ Rb @ fb
        D, E = Mo.copy(), bo.copy()
        per = []
        for arm, s, ka in zip(self.arms, self.slices, kin["arms"]):
            Jth = np.linalg.solve(ka["PJ"], ka["PX"])
            M, nle = arm.mass_matrix(q[s]), arm.bias(q[s], qd[s])
            dd0 = self.dd0(kin, ka, kin["w"], ka["drift"])
            D += Jth.T @ M @ Jth
            E += Jth.T @ (M @ dd0 + nle)
            per.append((M, nle))
        return D, E, Mo, bo, per

    def numbers(self, q, qd):
        """The closed chain on the surface at (theta, theta'), as mac's model names them (002 eq.
        8, 13-14): D, E, G, B = J_theta', rho = [Phi; r_p], J_r, J_r', nu, J_theta (stacked) and
        dE/dtheta' (exact by central differences: E is quadratic in the rates)."""
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        kin = self.kinematics(q, qd)
        D, E = self.D_E(q, qd, kin)[:2]
        E_at = lambda u: self.D_E(q, u, self.kinematics(q, u))[1]
        G = E_at(np.zeros_like(qd))
        dE = np.column_stack([(E_at(qd + e) - E_at(qd - e)) / 2 for e in np.eye(len(qd))])
        Jth = np.vstack([np.linalg.solve(a["PJ"], a["PX"]) for a in kin["arms"]])
        rho, J_r, J_r_dot = self.coordinates(kin)
        return [D, E[:, None], G[:, None], Jth.T, rho[:, None], J_r, J_r_dot, kin["nu"][:, None], Jth, dE]

    # ------------------------------------------------------------------ 003's law
    def tick(self, x, ref, meas, state) -> Tick:
        """u = tau and the next state of one tick at the measured x = [theta; theta'], ref (k, 3)
        (rows r_p..., f_nd; columns value, rate, acceleration), meas = [f_n], state =
        [beta (10 per body); int(f_n - f_nd)]."""
        o = self.system.controller.options
        ad, sl = o.adaptation, o.sliding
        n = len(x) // 2
        q, qd = np.asarray(x[:n], float), np.asarray(x[n:], float)
        kin = self.kinematics(q, qd)
        nu = kin["nu"]
        r, J_r, J_r_dot = self.coordinates(kin)
        k = len(r)
        r_drift0 = J_r_dot[0] @ nu                               # Phi'' = J_phi nu' + J_phi' nu
        rd = J_r @ nu                                            # (002, eq. 13-14)
        ref = np.asarray(ref, float)
        r_pd, rd_pd, rdd_pd, f_nd = ref[:-1, 0], ref[:-1, 1], ref[:-1, 2], ref[-1, 0]
        Lam = np.diag(sl["lambda"][:-1])                         # Lambda on the motion coordinates
        K_lam = sl["lambda"][-1]                                 # K_lambda on f_n
        R_p = np.asarray(sl["R"][:-1], float)                    # K_d's gains per motion coordinate
        e, ed = r[1:] - r_pd, rd[1:] - rd_pd
        s = ed + Lam @ e                                         # (eq. 38)
        rr_d = rd_pd - Lam @ e                                   # (eq. 35-36)
        rr_dd = rdd_pd - Lam @ ed
        J_inv = np.linalg.inv(J_r)
        L = J_inv[:, 1:]                                         # (eq. 29-30)
        nu_r = L @ rr_d
        nud_r = J_inv @ (np.r_[0.0, rr_dd] - J_r_dot @ nu_r)     # (eq. 37)
        Y1 = self.Y1(q, qd, nud_r, nu_r, kin)
        Ls = L @ s
        sigma = Y1.T @ Ls                                        # (remark 4)
        beta, integ = np.asarray(state[:-1], float), float(state[-1])
        phi = -beta * np.clip(sigma / ad["boundary"], -1, 1)     # (eq. 40, sat for sgn)
        f_n = float(meas[0])
        e_f = f_n - f_nd
        int_next = integ + o.period * e_f
        f_c = f_nd - K_lam * e_f - ad["force_integral"] * int_next   # (eq. 42) and mac's K_I
        # (eq. 39), K = 0 (no armature); K_d = J_r' diag(R) J_r, positive definite in the twist,
        # so that K_d L s = J_r' [0; R_p s] (J_r L = [0; I]): one gain per motion coordinate
        Kds = J_r.T @ np.r_[0.0, R_p * s]
        T0 = Y1 @ phi - Kds
        D, E, Mo, bo, per = self.D_E(q, qd, kin)
        J_phi = J_r[0]
        # the force term: the model's contact force under T equals f_c (from D nu' + E = T -
        # J_phi' f_n and Phi'' = J_phi nu' + r_drift0 = 0)
        DJ = np.linalg.solve(D, J_phi)
        f_model = (DJ @ (T0 - E) + r_drift0) / (J_phi @ DJ)
        T = T0 + J_phi * (f_c - f_model)
        G = np.hstack([ka["PX"].T for ka in kin["arms"]])
        Jth = np.vstack([np.linalg.solve(ka["PJ"], ka["PX"]) for ka in kin["arms"]])
        B = Jth.T                                                # T = B tau (002, eq. 8)
        P = self.P
        R = kin["R"]
        if o.internal_wrench == "free":
            # the minimum weighted-energy distribution (002 eq. 36-37): tau = W^-1 B' (B W^-1 B')^-1 T
            W = np.ones(B.shape[1]) if o.load_weights is None else np.asarray(o.load_weights, float)
            BW = B @ np.diag(1 / W) @ B.T
            tau_all = np.diag(1 / W) @ B.T @ np.linalg.solve(BW, T)
            systems = [J_r, D, BW]
        else:
            # 003 eq. 54-55 with the commanded internal wrench (the closed chain's law)
            Fc = J_phi * f_n
            acc = np.linalg.solve(D, T - E - Fc)
            mu = np.linalg.solve(G @ G.T, Mo @ acc + bo + Fc)
            taus = []
            for i, (arm, s_, ka) in enumerate(zip(self.arms, self.slices, kin["arms"])):
                f = np.asarray(o.internal_wrench[self.system.arms[i].name], float)
                lam = ka["PX"] @ mu + P @ np.r_[R @ f[:3], R @ f[3:]]
                tdd = np.linalg.solve(ka["PJ"], ka["PX"] @ acc
                                      + P @ (np.r_[np.cross(kin["w"], np.cross(kin["w"], ka["r"])), 0, 0, 0] - ka["drift"]))
                taus.append(pin.rnea(arm.model, arm.data, arm.pin_q(q[s_]), qd[s_], tdd) + ka["PJ"].T @ lam)
            tau_all = np.concatenate(taus)
            systems = [J_r, D, G @ G.T]
        beta_next = np.clip(beta + o.period * ad["gamma"] * np.abs(sigma), 0, ad["bounds"] * np.abs(self.alpha))  # (eq. 41)
        # the round-off's scale: the magnitudes of the terms that make up T.  s = e' + Lambda e
        # cancels (r_p - r_pd near the reference): its error is eps times its terms'
        # magnitudes s_mag; sigma = Y1' L s carries it (|Y1|' |L| s_mag), and in the boundary
        # layer's linear zone phi_i = -beta_i sigma_i / epsilon multiplies it by beta_i / epsilon
        s_mag = np.abs(rd[1:]) + np.abs(rd_pd) + np.diag(Lam) * (np.abs(r[1:]) + np.abs(r_pd))
        lin = np.abs(sigma) < ad["boundary"]
        dphi = np.where(lin, beta * (np.abs(Y1).T @ (np.abs(L) @ s_mag)) / ad["boundary"], 0.0)
        scale = float((np.abs(Y1) @ (np.abs(phi) + dphi)).max() + (np.abs(J_r.T) @ np.r_[0.0, R_p * s_mag]).max()
                      + np.abs(J_phi).max() * (abs(f_c) + abs(f_model)))
        kappa = max(np.linalg.cond(m) for m in systems + [ka["PJ"] for ka in kin["arms"]])
        return Tick(tau=tau_all, state_next=np.r_[beta_next, int_next], sigma=sigma, T=T, s=s,
                    sigma_mag=np.abs(Y1).T @ (np.abs(L) @ s_mag), scale=scale, kappa=kappa)
