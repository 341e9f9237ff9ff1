"""The simulated arms ("plants"): Pinocchio for the links, the motors and springs beside it.

One plant per actuation of :func:`mac.laws.actuation`:

=========================  ================================  ===============================
plant                      state ``x`` the controller reads  input ``u``
=========================  ================================  ===============================
:class:`Plant`             ``[q, qd]``                       joint torques (N m, N)
:class:`ContactPlant`      ``[q, qd]`` (and ``meas``)        joint torques; arms touching planes
:class:`MotorPlant`        ``[q, qd, i]`` (L = 0: ``[q, qd]``)  armature voltages (V)
:class:`FlexiblePlant`     ``[q, qd, theta, theta_d]``       link-side motor torques (N m)
:class:`ClosedChainPlant`  ``[q, qd]`` of every arm          joint torques
:class:`FlexibleClosedChainPlant`  ``[q, qd, theta, theta_d]``  link-side motor torques
:class:`SurfacePlant`      ``[q, qd]`` of every arm          joint torques; the object on Phi = 0
=========================  ================================  ===============================

The models are the contract's (the design brief's Extensions; 001 eq. 2, 004):

* motors: ``(M(q) + G^2 Jm) qdd + C qd + g(q) + G^2 B qd = G kt i`` and
  ``L di/dt = u - R i - ke G qd``; with L = 0 on every joint ``i = (u - ke G qd) / R``;
* flexible joints: ``M(q) qdd + C qd + g(q) = K (theta - q)`` and
  ``G^2 Jm theta_dd + K (theta - q) = u`` (theta = motor angle / G, link side; M the links'
  alone; the motors' viscous B is not in this model).

Pinocchio has neither motors nor elastic joints: the links are Pinocchio's (``aba``,
``constraintDynamics`` for a closed chain), the rotor inertia G^2 Jm is put into the motor
plant's ``model.armature`` here from ``arms[].motors`` (never from the file's ``armature:``,
which must be off: it would count the rotor twice), and the flexible plants' rotors are
separate inertias coupled to the links by the springs.  Masses and inertias of the links
(and of a held object) are scaled by ``1 + perturbation``; the motor constants and springs
are exact.  Joint friction the controller does not model, ``tau_f = b qd + fc tanh(qd /
FRICTION_EPS)`` per joint (viscous b, N m s/rad; Coulomb fc, N m, smoothed over
``FRICTION_EPS`` = 0.05 rad/s so that the fixed-step RK4 stays stable: its slope fc / (eps I) on a
joint of inertia I must stay well below 2.8 / dt), opposes the torque on
the links in every plant; none unless ``params`` gives ``viscous`` / ``coulomb``.

Every plant has the interface :func:`mac.harness.simulate.simulate` uses: a full plant state
``s`` (a flat vector: configuration, velocity, then the motors' states), its time derivative
in the tangent space ``derivative(s, u)``, ``advance(s, ds)`` (s "+" ds: a Lie-group step for
the object's free flyer), ``state(s)`` (the measured ``x`` in the controller's order),
``initial_state(q0, qd0, x0=None)``, ``links(s)`` (q, qd), ``measure_state(s)`` (y, y') and
``joint_torque(s, u)`` (the torque on the links).

One module per plant kind; this package re-exports every name, so that
``mac.harness.plants.<name>`` is what it was when the plants were one module:

==============================  ================================================================
:mod:`.params`                  ``params`` (the links' actual parameters), the joints' friction
:mod:`.state`                   the state interface above (``_StatePlant``)
:mod:`.rigid`                   :class:`Plant`: rigid torque-driven free arms
:mod:`.contact`                 :class:`ContactPlant`: arms touching planes, wrist sensors (001, eq. 17)
:mod:`.box`                     :class:`BoxPlant`: arms squeezing a free box (000 sec. 4)
:mod:`.motor`                   :class:`MotorPlant`: DC motors, voltages in (001, eq. 2)
:mod:`.flexible`                :class:`FlexiblePlant`: elastic joints (004)
:mod:`.closed_chain`            :class:`ClosedChainPlant`: arms holding one object
:mod:`.flexible_closed_chain`   :class:`FlexibleClosedChainPlant`: the same, elastic joints (004)
:mod:`.surface`                 :class:`SurfacePlant`: the object on a surface (002, eq. 10-14; 003, eq. 7)
:mod:`.factory`                 :func:`make_plant`, :func:`nominal_params`, :func:`scaled_params`
==============================  ================================================================
"""
from __future__ import annotations

# every name of the former single module, its private ones too (mac.harness and the tests import them)
from .box import BoxPlant
from .closed_chain import HINGE_POINT, ClosedChainPlant
from .contact import ContactPlant, contact_overrides, face_moment_and_rate
from .factory import make_plant, nominal_params, scaled_params
from .flexible import FlexiblePlant, _rotor, _stiffness
from .flexible_closed_chain import FlexibleClosedChainPlant
from .motor import MotorPlant, _no_armature, motor_arrays
from .params import (FRICTION_EPS, FRICTION_FIELDS, MOTOR_FIELDS, STIFFNESS_FIELD, _check_params, _read_params,
                     apply_params, friction_params, joint_friction, motor_params, stiffness_params)
from .rigid import Plant
from .state import _StatePlant
from .surface import (SURFACE_TOLERANCE, SurfacePlant, SurfaceSolution, _object_transform, _surface_kinematics,
                      check_on_surface, surface_coordinates, surface_value)

__all__ = ["FRICTION_EPS", "BoxPlant", "ClosedChainPlant", "ContactPlant", "FlexibleClosedChainPlant", "FlexiblePlant", "MotorPlant", "Plant",
           "SurfacePlant", "SurfaceSolution", "check_on_surface", "surface_coordinates", "surface_value",
           "apply_params", "joint_friction", "make_plant", "motor_arrays", "motor_params", "nominal_params",
           "stiffness_params"]
