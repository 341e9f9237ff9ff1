# Seed 003's adaptive sliding mode (eq. 35-43) in space: two PUMA 560 slide the box of
# two_puma560_slide.yaml (002's law) on the table top z = -0.25 m: Phi = -(z + 0.25) at the box's
# bottom face, 0.1 m below its centre, so f_n > 0 presses the box down.  Motion coordinates: the
# contact point's x, y and the box's ZYX angles (the law holds pitch and roll at 0).  The
# controller's box is 4 kg, the plant's 6 kg (simulate.plant.object); the estimates beta of
# |alpha| (10 inertial parameters per link, 12 links, and the box's: 130) start at the model's
# and adapt (gamma), projected onto [0, 3 |alpha(0)|].  sliding.lambda: Lambda = 20 /s on the
# motion coordinates, K_lambda = 0.5 on f_n (003 eq. 42); sliding.R: K_d per motion coordinate
# (K_d = J_r' diag(R) J_r; f_n's entry unused), lowered on the angles as in 002's example (the
# box's 0.2-0.4 kg m^2 at a 1 ms tick); the force control with mac's integral term
# (adaptation.force_integral, K_I = 300 /s); the boundary layer 0.2 (at 0.05 the adaptive
# term's linear-zone gain beta |Y1|^2 / epsilon outgrows the 1 ms tick: f_n oscillates with
# period 3 ticks); the arms squeeze the box with 20 N (controller.internal_wrench, 003 eq. 55).
# The move of two_puma560_slide.yaml: f_nd 10 -> 15 N, the box 5 cm along x and y, 0.2 rad yaw.
name: two_puma_slide_adaptive
gravity: [0, 0, -9.81]
arms:
  - name: left
    dh: puma560
    base: {xyz: [0, 0.55, 0]}
  - name: right
    dh: puma560
    base: {xyz: [0, -0.55, 0]}
object:
  mass: 4.0
  com: [0, 0, 0]
  inertia: [0.05, 0.03, 0.06, 0, 0, 0]
  grasps:
    left:  {xyz: [0, 0.15, 0], rpy: [1.5707963267948966, 0, 0]}
    right: {xyz: [0, -0.15, 0], rpy: [-1.5707963267948966, 0, 0]}
  constraint:
    surface: -(z + 0.25)
    point: [0, 0, -0.1]
    coordinates: [x, y, yaw, pitch, roll]
task:
  orientation: zyx
controller:
  formulation: adaptive_sliding_mode
  internal_wrench:                      # a 20 N squeeze along the box's y (003 eq. 55's F_I)
    left: [0, -20, 0, 0, 0, 0]
    right: [0, 20, 0, 0, 0, 0]
  sliding:
    lambda: [20, 20, 20, 20, 20, 0.5]
    R: [300, 300, 20, 20, 20, 300]
  adaptation: {gamma: 10, bounds: 3, boundary: 0.2, force_integral: 300}
simulate:
  object_pose: [0.55, 0, -0.15, 0, 0, 0]
  q0: [0, 0.7, 3.0, 0, 0.5, 0,  0, 0.7, 3.0, 0, 0.5, 0]
  duration: 2.0
  window: [0.5, 2.0]                    # after the start's force transient
  offset: [0, 0, 0, 0, 0, 10]
  move: [0.05, 0.05, 0.2, 0, 0, 5]
  move_time: [0.2, 1.5]
  plant:
    object: {mass: 6.0}
