# The two flexible planar 3-link arms of examples/two_planar3_flexible.yaml (seed 004's
# cooperative flexible-joint system: per arm D(q) qdd + C qd + G(q) = K (q_m - q) + J' F,
# D_m q_m_dd - K (q - q_m) = u; here D_m = G^2 Jm, q_m = theta, x = [q, qd, theta, theta_d])
# holding the 40 kg object, under seed 004's own controller: the load-position law of its
# Proposition 1 (eq. 27-33, s_o = e' + Lambda e on the object's pose) and the internal force law
# of its Theorem (eq. 39-44), the internal force computed from the spring torques (no wrist
# force sensor) (docs/laws/flexible_passivity.md, "Arms holding an object").
# The arms, the springs and the rotors are two_planar3_flexible.yaml's (gear 100, rotor_inertia
# 1e-4 kg m^2: G^2 Jm = 1.0 kg m^2; K = 2e4 N m/rad; chosen, 004 gives no numbers); the
# commanded internal wrench squeezes the object with 50 N along its x axis.  The gains are
# the law's defaults (controller.passivity), chosen in the doc ("Gains").
name: two_planar3_flexible_passivity
gravity: [0, -9.81, 0]
arms:
  - name: arm1
    dh: planar3
    base: {xyz: [-1.25, 0, 0]}
    motors: {gear: 100, rotor_inertia: 1.0e-4}
    joint_stiffness: 2.0e4
  - name: arm2
    dh: planar3
    base: {xyz: [1.25, 0, 0], rpy: [0, 0, 3.141592653589793]}
    motors: {gear: 100, rotor_inertia: 1.0e-4}
    joint_stiffness: 2.0e4
object:
  mass: 40.0
  com: [0, 0, 0]
  inertia: [1.0, 1.0, 4.0, 0, 0, 0]     # Izz = I0; Ixx, Iyy never excited in the plane
  grasps:
    arm1: {xyz: [-0.25, 0, 0]}
    arm2: {xyz: [0.25, 0, 0], rpy: [0, 0, 3.141592653589793]}
task:
  orientation: planar
controller:
  formulation: flexible_passivity
  internal_wrench:                       # f_d: object frame, at each grasp (they sum to zero)
    arm1: [50, 0, 0, 0, 0, 0]
    arm2: [-50, 0, 0, 0, 0, 0]
simulate:
  object_pose: [0, 1.5, 0]
  q0: [1.2, -1.0, -0.2, -1.2, 1.0, 0.2]
  duration: 2.0
  dt: 0.0001
  rate: 1000
  move: [0.3, 0.2, 0.3]
  move_time: [0, 1.5]
