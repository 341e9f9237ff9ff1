# The two planar 3-link arms of seed 002 (section 4) holding their common object, in free
# motion (no environment surface yet).  Arm parameters: the built-in planar3 table (m = 10, 10,
# 5 kg; L = 1.25, 1.25, 0.2 m); bases 2 d = 2.5 m apart (d = 1.25 m); object m0 = 40 kg,
# I0 = 4 kg m^2 (the paper's true values), held at +-0.25 m from its centre (the paper gives
# no grasp offsets).  Arm 2 is mirrored (base turned by pi), as L_2 = diag(-1, 1, -1) in the
# paper.  Kutzbach-Grubler in the plane: 3 (1 - 2) + 6 = 3 = [x, y, yaw].
name: two_planar
gravity: [0, -9.81, 0]
arms:
  - name: arm1
    dh: planar3
    base: {xyz: [-1.25, 0, 0]}
  - name: arm2
    dh: planar3
    base: {xyz: [1.25, 0, 0], rpy: [0, 0, 3.141592653589793]}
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
  move: [0.3, 0.2, 0.3]
  move_time: [0, 1.5]
