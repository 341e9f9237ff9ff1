# Two UR5 holding a box between them (closed chain, the benchmark's two-arm case).
# Kutzbach-Grubler: 6 (1 - 2) + 12 = 6.
name: two_ur5
gravity: [0, 0, -9.81]
arms:
  - name: left
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    tip: tool0
    base: {xyz: [0, 0.6, 0], rpy: [0, 0, -1.5707963267948966]}
  - name: right
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    tip: tool0
    base: {xyz: [0, -0.6, 0], rpy: [0, 0, 1.5707963267948966]}
object:
  mass: 3.0
  com: [0, 0, 0]
  inertia: [0.03, 0.02, 0.04, 0, 0, 0]
  grasps:
    left:  {xyz: [0, 0.15, 0], rpy: [1.5707963267948966, 0, 0]}    # tool z along -y
    right: {xyz: [0, -0.15, 0], rpy: [-1.5707963267948966, 0, 0]}  # tool z along +y
task:
  orientation: zyx
controller:
  formulation: closed_chain
  poles: {zeta: 1.0, omega_n: 10.0}
  lq: {q: 100.0, r: 0.01, horizon: null}
simulate:
  object_pose: [0.3, 0, 0.3, 0, 0, 0]
  q0: [1.57, -2.0, 1.5, -2.0, -1.57, 0,  1.57, -2.0, 1.5, -2.0, -1.57, 0]   # IK guess
  duration: 2.0
  move: [0.05, 0.05, 0.1, 0.2, 0.1, -0.1]
  move_time: [0, 1.5]
