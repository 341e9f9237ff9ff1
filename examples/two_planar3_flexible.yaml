# The two planar 3-link arms of examples/two_planar3.yaml (seed 002, section 4: the built-in
# planar3 table, bases 2.5 m apart, the 40 kg object held at +-0.25 m) with elastic joints, the
# cooperative flexible-joint system of seed 004 (Zribi & Ahmad): per arm
#   D(q) qdd + C qd + G(q) = K (q_m - q) + J' F,   D_m q_m_dd - K (q - q_m) = u,
# here with D_m = G^2 Jm and q_m = theta (link side), x = [q, qd, theta, theta_d].
# Seed 004 gives no numerical values (no stiffness, no motor inertia: its text is the model and
# the control law only), so these are chosen: gear 100 and rotor_inertia 1e-4 kg m^2 for every
# joint (G^2 Jm = 1.0 kg m^2, against link-side inertias of 0.25-61 kg m^2), joint stiffness
# K = 2e4 N m/rad for every joint; the lowest elastic natural frequency of a joint, at least
# sqrt(K / (G^2 Jm)) = 141 rad/s, is 14 times the controller's omega_n = 10 rad/s.
name: two_planar_flexible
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
  formulation: closed_chain
  poles: {zeta: 1.0, omega_n: 10.0}
  lq: {q: 100.0, r: 0.01, horizon: null}
simulate:
  object_pose: [0, 1.5, 0]
  q0: [1.2, -1.0, -0.2, -1.2, 1.0, 0.2]
  duration: 2.0
  dt: 0.0001      # 10 kHz: the law cancels the springs in continuous time (docs/laws/motor_voltage.md, "Sampled data")
  rate: 10000
  move: [0.3, 0.2, 0.3]
  move_time: [0, 1.5]
