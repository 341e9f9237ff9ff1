# Three UR5 holding a triangular plate (a three-arm closed chain).  Bases on a circle of
# radius 0.75 m at 0, 120 and 240 deg, each turned to face the centre; the plate is gripped at
# radius 0.2 m with each tool's z axis pointing to the plate's centre.
# Kutzbach-Grubler: 6 (1 - 3) + 18 = 6.  The reference is a quintic move of the plate.
name: three_ur5
gravity: [0, 0, -9.81]
arms:
  - name: a
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    tip: tool0
    base: {xyz: [0.75, 0, 0], rpy: [0, 0, 3.141592653589793]}
  - name: b
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    tip: tool0
    base: {xyz: [-0.375, 0.649519052838329, 0], rpy: [0, 0, -1.0471975511965976]}
  - name: c
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    tip: tool0
    base: {xyz: [-0.375, -0.649519052838329, 0], rpy: [0, 0, 1.0471975511965976]}
object:
  mass: 2.0
  com: [0, 0, 0]
  inertia: [0.01, 0.01, 0.02, 0, 0, 0]
  grasps:
    a: {xyz: [0.2, 0, 0], rpy: [0, -1.5707963267948966, 0]}
    b: {xyz: [-0.1, 0.17320508075688773, 0], rpy: [0, -1.5707963267948966, 2.0943951023931953]}
    c: {xyz: [-0.1, -0.17320508075688773, 0], rpy: [0, -1.5707963267948966, -2.0943951023931953]}
task:
  orientation: zyx
controller:
  formulation: closed_chain
  poles: {zeta: 1.0, omega_n: 10.0}
  lq: {q: 100.0, r: 0.01, horizon: null}
simulate:
  object_pose: [0, 0, 0.35, 0, 0, 0]
  q0: [0, -2.0, 1.5, -0.5, -1.57, 0,  0, -2.0, 1.5, -0.5, -1.57, 0,  0, -2.0, 1.5, -0.5, -1.57, 0]  # IK guess
  duration: 2.0
  move: [0.05, -0.05, 0.1, 0.2, 0.1, -0.1]
  move_time: [0, 1.5]
