# Two 7-DOF Franka Panda arms (example-robot-data) holding a box: a redundant closed chain.
# Kutzbach-Grubler: 6 (1 - 2) + 14 = 8 degrees of freedom, 6 of them the box pose (the
# outputs) and 2 the arms' self-motion (each arm's elbow swinging about its shoulder-wrist
# line with its hand fixed), damped in each arm's Jacobian null space by
# H_i = -null_damping theta_i' (000, eq. 12, as examples/panda.yaml's single arm).
name: two_panda
gravity: [0, 0, -9.81]
arms:
  - name: left
    urdf: package://example-robot-data/robots/panda_description/urdf/panda.urdf
    tip: panda_hand
    base: {xyz: [0, 0.35, 0]}
  - name: right
    urdf: package://example-robot-data/robots/panda_description/urdf/panda.urdf
    tip: panda_hand
    base: {xyz: [0, -0.35, 0]}
object:
  mass: 2.0
  com: [0, 0, 0]
  inertia: [0.02, 0.015, 0.025, 0, 0, 0]
  grasps:                                 # each hand frame in the box frame: the hands
    left:  {xyz: [0, 0.15, 0.05], rpy: [3.141592653589793, 0, 0]}   # point down (z along -z)
    right: {xyz: [0, -0.15, 0.05], rpy: [3.141592653589793, 0, 0]}  # on the box's side edges
task:
  orientation: zyx
controller:
  formulation: closed_chain
  poles: {zeta: 1.0, omega_n: 10.0}
  lq: {q: 100.0, r: 0.01, horizon: null}
  null_damping: 10.0
simulate:
  object_pose: [0.5, 0, 0.3, 0, 0, 0]
  q0: [0, -0.3, 0, -2.3, 0, 2.0, 0.8,  0, -0.3, 0, -2.3, 0, 2.0, 0.8]   # IK guess
  duration: 2.0
  move: [0.05, 0.05, 0.1, 0.2, 0.1, -0.1]
  move_time: [0, 1.5]
