"""002's variable-structure law (eq. 22-37) written out in numpy on the closed chain's matrices
of tests/asm_reference.py (Pinocchio and the surface's coordinates by hand, no CasADi function
of mac's), and the round-off scale of its torque: shared by tests/test_variable_structure.py
(the double step against it) and tests/test_firmware.py (the float chip against the float host)."""
from __future__ import annotations

import numpy as np


def sliding_terms(system, numbers, x, ref, f_n, integral) -> dict:
    """002's switching functions and equivalent motion (eq. 22, 25, 35) in numpy, the gains
    in the paper's order (f_n first), with the model's matrices at x (`numbers`:
    asm_reference.Reference(system).numbers)."""
    o = system.controller.options
    g = {k: np.r_[v[-1], v[:-1]] for k, v in o.sliding.items() if k != "bounds_state"}  # (f_n, r_p...) first
    n = len(x) // 2
    D, E, G, B, rho, Jr, Jrd, nu, Jth, dE = numbers(x[:n], x[n:])
    rho, nu = rho.ravel(), nu.ravel()
    rd = Jr @ nu
    e_p, ed_p = rho[1:] - ref[:-1, 0], rd[1:] - ref[:-1, 1]
    e_f = f_n - ref[-1, 0]
    sigma = integral + o.period * e_f
    lam, K1 = g["lambda"][1:], g["lambda"][0]
    s = np.r_[K1 * sigma, ed_p + lam * e_p]
    rd_eq = np.r_[-K1 * sigma, ref[:-1, 1] - lam * e_p]
    rdd_eq = np.r_[-K1 * e_f, ref[:-1, 2] - lam * ed_p]
    nu_eq = np.linalg.solve(Jr, rd_eq)
    nud_eq = np.linalg.solve(Jr, rdd_eq - Jrd @ nu_eq)
    return dict(g=g, D=D, G=G.ravel(), B=B, Jr=Jr, Jth=Jth, dE=dE, nu=nu, s=s, sigma=sigma,
                nu_eq=nu_eq, nud_eq=nud_eq, rd_eq=rd_eq, rdd_eq=rdd_eq, rho=rho)


def reference_torque(system, numbers, x, ref, f_n, integral, bounds=None):
    """002 Theorem 2 (eq. 34, 37) in numpy on :func:`sliding_terms`: (tau, T, B, sigma).
    `bounds`: delta_T (paper order) as a function of :func:`sliding_terms`' dict (002 eq. 25's
    delta_T of the state), default the constant ``controller.sliding.bounds``."""
    k = sliding_terms(system, numbers, x, ref, f_n, integral)
    g, Jr, s = k["g"], k["Jr"], k["s"]
    C_nu_eq = 0.5 * k["dE"] @ (k["Jth"] @ k["nu_eq"])
    dT = g["bounds"] if bounds is None else bounds(k)
    reach = g["R"] * s + (g["epsilon"] + dT) * np.clip(s / g["boundary"], -1, 1)
    T = k["D"] @ k["nud_eq"] + C_nu_eq + k["G"] + Jr[0] * f_n - Jr.T @ reach
    W = np.asarray(system.controller.options.load_weights, float)
    B = k["B"]
    tau = np.diag(1 / W) @ B.T @ np.linalg.solve(B @ np.diag(1 / W) @ B.T, T)
    return tau, T, B, k["sigma"]


def roundoff_scale(system, numbers, x, ref, f_n, integral) -> tuple[float, float]:
    """(scale, kappa) of the law's round-off at x: T's entries are sums whose terms' magnitudes
    add up to `scale` (N, N m), each rounded to eps relative (a random-walk sum of ~10 terms:
    < 8 eps scale), through the solves with J_r, D and B W^-1 B' whose largest 2-norm
    condition number is kappa; the torque's error is then below 8 eps kappa scale."""
    k = sliding_terms(system, numbers, x, ref, f_n, integral)
    g = k["g"]
    scale = (np.abs(k["D"]) @ np.abs(k["nud_eq"]) + 0.5 * np.abs(k["dE"]) @ np.abs(k["Jth"] @ k["nu_eq"])
             + np.abs(k["G"]) + np.abs(k["Jr"][0] * f_n)
             + np.abs(k["Jr"].T) @ (np.abs(g["R"] * k["s"]) + g["epsilon"] + g["bounds"])).max()
    W = np.asarray(system.controller.options.load_weights, float)
    B = k["B"]
    kappa = max(np.linalg.cond(M) for M in (k["Jr"], k["D"], B @ np.diag(1 / W) @ B.T))
    return float(scale), float(kappa)
