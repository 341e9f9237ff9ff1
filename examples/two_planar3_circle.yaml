# Seed 002's simulation (section 4): two planar 3-link arms holding one object that slides on a
# circular surface of radius a = 1 m, by variable-structure control (002, Theorem 2, eq. 34-37).
# Arm parameters: the built-in planar3 table (m = 10, 10, 5 kg; L = 1.25, 1.25, 0.2 m); bases
# 2 d = 2.5 m apart; arm 2 mirrored (L_2 = diag(-1, 1, -1) in the paper).  The controller's
# object is 002's estimate, m0 = 20 kg and I0 = 2 kg m^2; the plant's is the true one, 40 kg
# and 4 kg m^2 (simulate.plant.object).  The object presses outward on a ring of radius 1:
# Phi = sqrt(x^2 + y^2) - 1, f_n > 0 pushing outward.  First simulation of 002: the orthogonal
# curvilinear coordinates r_p1 = -(r_f + a) phi (the arc length, phi = atan2(y, x)) and
# r_p2 = theta (the object's yaw).  The paper prints no trajectory (its figures are lost in
# this copy): the object slides 0.5 m along the ring and turns 0.2 rad, and the normal force
# goes from 20 N to 30 N, along quintics over [0.5, 2.5] s.  Gains as printed: s_f = 0.01
# int(e_f), s_p = e' + 20 e, R = diag(3000, 1000, 1000), epsilon = 1, Delta = 0.005 (here in
# mac's output order r_p1, r_p2, f_n).
name: two_planar_circle
gravity: [0, -9.81, 0]
arms:
  - name: arm1
    dh: planar3
    base: {xyz: [-1.25, 0, 0]}
  - name: arm2
    dh: planar3
    base: {xyz: [1.25, 0, 0], rpy: [0, 0, 3.141592653589793]}
object:
  mass: 20.0                            # the controller's estimate (true: 40 kg)
  com: [0, 0, 0]
  inertia: [1.0, 1.0, 2.0, 0, 0, 0]     # Izz = I0's estimate (true: 4 kg m^2)
  grasps:
    arm1: {xyz: [-0.25, 0, 0]}
    arm2: {xyz: [0.25, 0, 0], rpy: [0, 0, 3.141592653589793]}
  constraint:
    surface: sqrt(x**2 + y**2) - 1
    point: [0, 0, 0]
    coordinates: ["-sqrt(x**2 + y**2) * atan2(y, x)", "yaw"]
task:
  orientation: planar
controller:
  formulation: variable_structure
  sliding:
    lambda: [20, 20, 0.01]
    R: [1000, 1000, 3000]
    epsilon: [1, 1, 1]
    boundary: [0.005, 0.005, 0.005]
simulate:
  object_pose: [0, 1, 0]
  q0: [1.2, -1.0, -0.2, -1.2, 1.0, 0.2]
  duration: 3.0
  window: [0.1, 3.0]                    # the errors after the start (from rest, the object 40 kg)
  offset: [0, 0, 20]                    # the force reference starts at 20 N
  move: [0.5, 0.2, 10]
  move_time: [0.5, 2.5]
  plant:
    object: {mass: 40.0, inertia: [1.0, 1.0, 4.0, 0, 0, 0]}
