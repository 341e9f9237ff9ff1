# Seed 003's adaptive sliding mode (eq. 35-43) on seed 002's case: two planar 3-link arms
# holding one object that slides on a ring of radius 1 m (see two_planar3_circle.yaml).  The
# controller's object is 20 kg and 2 kg m^2, the plant's 40 kg and 4 kg m^2; the estimates
# beta of |alpha| (10 inertial parameters per link and for the object) start at the model's
# and adapt (gamma), projected onto [0, 3 |alpha(0)|].  sliding.lambda: Lambda = 20 /s on the
# motion coordinates and K_lambda = 0.5 on f_n (003 eq. 42); sliding.R: K_d.
name: two_planar_adaptive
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
  inertia: [1.0, 1.0, 2.0]
  grasps:
    arm1: {xyz: [-0.25, 0, 0]}
    arm2: {xyz: [0.25, 0, 0], rpy: [0, 0, 3.141592653589793]}
  constraint:
    surface: sqrt(x**2 + y**2) - 1
    coordinates: ["-sqrt(x**2 + y**2) * atan2(y, x)", "yaw"]
task: {orientation: planar}
controller:
  formulation: adaptive_sliding_mode
  sliding: {lambda: [20, 20, 0.5], R: [1000, 1000, 1000]}
  adaptation: {gamma: 10, bounds: 3, boundary: 0.05}
simulate:
  object_pose: [0, 1, 0]
  q0: [1.2, -1.0, -0.2, -1.2, 1.0, 0.2]
  duration: 3.0
  offset: [0, 0, 20]
  move: [0.5, 0.2, 10]
  move_time: [0.5, 2.5]
  plant:
    object: {mass: 40.0, inertia: [1.0, 1.0, 4.0]}
