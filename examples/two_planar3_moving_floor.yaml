# 002 with a moving surface (issue 27; 002 eq. 10, Phi(p, t) = 0): the two planar 3-link arms of
# two_planar3_circle.yaml hold the same object on a floor that rises and falls, y = 1 + 0.01
# (1 - cos(2 t)) (Phi = that - y, f_n > 0 pressing down on it; at rest at t = 0, where the run
# starts at rest), while it slides 0.1 m
# along x, turns 0.2 rad and presses from 20 N to 30 N along quintics over [0.5, 2.5] s.  The
# law takes the tick's time t (the C step_x's t; the generated law's fifth input) and removes
# the floor's own motion from the equivalent control (r' = J_r nu + dr/dt).  002's gains as in
# the circle example; the plant's object is the controller's (no modelling error).
name: two_planar_moving_floor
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
    surface: 1 + 0.01*(1 - cos(2*t)) - y  # a floor that rises 2 cm and falls, at rest at t = 0
    point: [0, 0, 0]
    coordinates: ["x", "yaw"]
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
  window: [0.1, 3.0]
  offset: [0, 0, 20]                    # the force reference starts at 20 N
  move: [0.1, 0.2, 10]
  move_time: [0.5, 2.5]
