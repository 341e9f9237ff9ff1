# Seed 003's adaptive sliding mode (eq. 35-43) on seed 002's case: two planar 3-link arms
# holding one object that slides on a ring of radius 1 m (see two_planar3_circle.yaml).  The
# controller's object is 20 kg and 2 kg m^2, the plant's 40 kg and 4 kg m^2; the estimates
# beta of |alpha| (10 inertial parameters per link and for the object) start at the model's
# and adapt (gamma), projected onto [0, 3 |alpha(0)|].  sliding.lambda: Lambda = 20 /s on the
# motion coordinates and K_lambda = 0.5 on f_n (003 eq. 42); sliding.R: K_d; the force control
# with mac's integral term (adaptation.force_integral, K_I = 300 /s); the arms squeeze the
# object with 20 N (controller.internal_wrench, 003 eq. 55).  The same move and force as
# two_planar3_circle.yaml, then 2.5 s at rest.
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
  internal_wrench:                      # a 20 N squeeze along the object's x (003 eq. 55's F_I)
    arm1: [20, 0, 0, 0, 0, 0]
    arm2: [-20, 0, 0, 0, 0, 0]
  sliding: {lambda: [20, 20, 0.5], R: [1000, 1000, 1000]}
  adaptation: {gamma: 10, bounds: 3, boundary: 0.05, force_integral: 300}
simulate:
  object_pose: [0, 1, 0]
  q0: [1.2, -1.0, -0.2, -1.2, 1.0, 0.2]
  duration: 5.0
  window: [0.1, 5.0]                    # the errors after the start (from rest, the object 40 kg)
  offset: [0, 0, 20]
  move: [0.5, 0.2, 10]
  move_time: [0.5, 2.5]
  plant:
    object: {mass: 40.0, inertia: [1.0, 1.0, 4.0]}
