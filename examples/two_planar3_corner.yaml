# 002 with two constraints (issue 27; 002 eq. 10-12 with Phi in R^k, k = 2): the two planar
# 3-link arms of two_planar3_circle.yaml hold the same object with its contact point (the object
# origin) in a corner: on a floor at y = 1 (Phi_1 = 1 - y, f_n1 > 0 pressing down on it) and
# against a wall at x = 0 (Phi_2 = -x, f_n2 > 0 pressing left into it).  The two constraints
# leave ny - k = 1 motion coordinate, the object's yaw about the corner; the outputs are
# yaw, f_n1, f_n2.  002's gains as in the circle example (s_f = 0.01 int(e_f) per force,
# s_p = e' + 20 e, R = 3000 per force and 1000 for yaw, epsilon = 1, Delta = 0.005).  The
# object turns 0.2 rad while f_n1 goes from 20 N to 30 N and f_n2 from 10 N to 5 N, along
# quintics over [0.5, 2.5] s; the plant's object is the controller's (no modelling error),
# so the closed loop is the designed sliding response.
name: two_planar_corner
gravity: [0, -9.81, 0]
arms:
  - name: arm1
    dh: planar3
    base: {xyz: [-1.25, 0, 0]}
  - name: arm2
    dh: planar3
    base: {xyz: [1.25, 0, 0], rpy: [0, 0, 3.141592653589793]}
object:
  mass: 20.0
  com: [0, 0, 0]
  inertia: [1.0, 1.0, 2.0, 0, 0, 0]
  grasps:
    arm1: {xyz: [-0.25, 0, 0]}
    arm2: {xyz: [0.25, 0, 0], rpy: [0, 0, 3.141592653589793]}
  constraint:
    surfaces: ["1 - y", "-x"]             # the floor y = 1, the wall x = 0
    point: [0, 0, 0]
    coordinates: ["yaw"]
task:
  orientation: planar
controller:
  formulation: variable_structure
  sliding:
    lambda: [20, 0.01, 0.01]
    R: [1000, 3000, 3000]
    epsilon: [1, 1, 1]
    boundary: [0.005, 0.005, 0.005]
simulate:
  object_pose: [0, 1, 0]
  q0: [1.2, -1.0, -0.2, -1.2, 1.0, 0.2]
  duration: 3.0
  window: [0.1, 3.0]
  offset: [0, 20, 10]                   # the force references start at 20 N and 10 N
  move: [0.2, 10, -5]
  move_time: [0.5, 2.5]
