"""Free arms squeezing a free box (000 sec. 4): :class:`BoxPlant`.

:class:`~mac.harness.plants.contact.ContactPlant`'s planes are the faces of a rigid box that
only the contacts and gravity move (Newton and Euler's equations, world axes), with a sticking
tangential spring-damper ``f_t = -k_t dt - b_t dt'`` at every tip in contact.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial.transform import Rotation

from .contact import ContactPlant

if TYPE_CHECKING:
    from ...describe import System


class BoxPlant(ContactPlant):
    """Free arms squeezing a free box (000 sec. 4): every environment plane is a face of the
    box, fixed to it where the file puts it at t = 0, and the box is a rigid body that only the
    contacts and gravity move.  The controller knows nothing of the box.

    A face pushes as :class:`ContactPlant`'s plane and, while in contact, holds the tip
    tangentially with a spring-damper to the point where the tip met it (a sticking contact:
    what carries the box's weight), ``f_t = -k_t dt - b_t dt'``; the box feels the opposite of
    every contact force at the tip.  State: the arms' (q, qd) and the box's position,
    quaternion (x, y, z, w), velocity and angular velocity (world); the controller reads
    x = [q, qd].

    Parameters
    ----------
    box : mapping
        ``mass`` (kg), ``inertia`` (3, 3) about the centre of mass in the box frame,
        ``pose`` (4, 4): the box frame (at its centre of mass) in the world at t = 0,
        ``tangential`` k_t (N/m, default the faces' k) and ``tangential_damping`` b_t (N s/m,
        default their b).
    others
        As :class:`ContactPlant`.
    """

    def __init__(self, system: System, perturbation: float = 0.0, params=None, *, box, **contact) -> None:
        super().__init__(system, perturbation, params, **contact)
        bad = set(box) - {"mass", "inertia", "pose", "tangential", "tangential_damping"}
        if bad or not {"mass", "inertia", "pose"} <= set(box):
            raise ValueError(f"box: expected mass, inertia, pose[, tangential, tangential_damping]; got {sorted(box)}")
        self.box_mass = float(box["mass"])
        self.box_inertia = np.asarray(box["inertia"], float).reshape(3, 3)
        T0 = np.asarray(box["pose"], float)
        self._T0 = T0
        Ri, ci = T0[:3, :3].T, T0[:3, 3]
        self.faces = []  # per arm: (point, normal) in the box frame, or None
        for ct in self.contacts:
            self.faces.append(None if ct is None else (Ri @ (ct[2] - ci), Ri @ ct[3]))
        self.k_t = [None if ct is None else float(box.get("tangential", ct[0])) for ct in self.contacts]
        self.b_t = [None if ct is None else float(box.get("tangential_damping", ct[1])) for ct in self.contacts]
        self.anchors = [None] * len(self.contacts)
        self._nc, self._nv = self.nq + 7, self.nq + 6
        self._box = None

    def initial_state(self, q0, qd0, x0=None) -> np.ndarray:
        s = super().initial_state(q0, qd0, x0)
        q, qd = s[:self.nq], s[self.nq:]
        quat = Rotation.from_matrix(self._T0[:3, :3]).as_quat()
        s = np.concatenate([q, self._T0[:3, 3], quat, qd, np.zeros(6)])
        self._set_box(s)
        # the tangential springs are slack at the start: each anchor where its tip is
        c, R = self._box[0], self._box[1]
        self.anchors = [None if f is None else R.T @ (self._tip(i, q, qd)[0] - c) for i, f in enumerate(self.faces)]
        return s

    def _set_box(self, s: np.ndarray) -> None:
        n = self.nq
        c, quat = s[n:n + 3], s[n + 3:n + 7]
        v, w = s[2 * n + 7:2 * n + 10], s[2 * n + 10:2 * n + 13]
        self._box = (c, Rotation.from_quat(quat).as_matrix(), v, w)

    def _plane(self, i: int, q: np.ndarray, qd: np.ndarray):
        c, R, v, w = self._box
        point, n = self.faces[i]
        r, nw = R @ point, R @ n
        return c + r, nw, v + np.cross(w, r), np.cross(w, nw)

    def _tangential(self, i: int, p: np.ndarray, v: np.ndarray, n: np.ndarray):
        """The sticking spring-damper to the point where the tip met the face."""
        if self.anchors[i] is None:
            return 0.0
        c, R, vb, w = self._box
        A = c + R @ self.anchors[i]
        dt, vt = p - A, v - (vb + np.cross(w, A - c))
        dt, vt = dt - (dt @ n) * n, vt - (vt @ n) * n
        return -self.k_t[i] * dt - self.b_t[i] * vt

    def links(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = self.nq
        return s[:n], s[n + 7:2 * n + 7]

    def derivative(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        self._set_box(s)
        q, qd = self.links(s)
        c, R, v, w = self._box
        force, torque = self.box_mass * np.asarray(self.system.gravity, float), np.zeros(3)
        for i in range(len(self.arms)):
            ct = self.contact_force(i, q, qd)
            if ct is not None:
                force -= ct[0]  # the box feels the opposite of the force on the tip
                torque -= np.cross(ct[2] - c, ct[0])
        Iw = R @ self.box_inertia @ R.T
        alpha = np.linalg.solve(Iw, torque - np.cross(w, Iw @ w))  # Euler's equations, world axes
        qdd = self.acceleration(q, qd, u)
        return np.concatenate([qd, v, w, qdd, force / self.box_mass, alpha])

    def advance(self, s: np.ndarray, ds: np.ndarray) -> np.ndarray:
        """s "+" ds: the box's rotation by exp(dtheta) R (world increment), the rest by addition."""
        n = self.nq
        out = np.array(s, dtype=float)
        out[:n] += ds[:n]
        out[n:n + 3] += ds[n:n + 3]
        R = Rotation.from_rotvec(ds[n + 3:n + 6]) * Rotation.from_quat(s[n + 3:n + 7])
        out[n + 3:n + 7] = R.as_quat()
        out[n + 7:] += ds[n + 6:]
        return out

    def wrench_state(self, s: np.ndarray) -> np.ndarray:
        self._set_box(s)
        return super().wrench_state(s)

    def measure_state(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self._set_box(s)
        return self.measure(*self.links(s))

    def extras(self, s: np.ndarray, u: np.ndarray) -> dict[str, np.ndarray]:
        """The box's pose: centre of mass (m) and rotation vector (rad), world."""
        n = self.nq
        return {"box": np.r_[s[n:n + 3], Rotation.from_quat(s[n + 3:n + 7]).as_rotvec()]}
