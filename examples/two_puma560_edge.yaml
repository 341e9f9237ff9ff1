# 002 with two constraints in space (issue 27; 002 eq. 10-12, Phi in R^2): the two PUMA 560 and
# the box of two_puma560_slide.yaml, the box's bottom edge point (0.1 m below its centre) held
# on the table top z = -0.25 m (Phi_1 = -(z + 0.25), f_n1 > 0 pressing down) and against a
# wall y = 0 (Phi_2 = -y, f_n2 > 0 pressing toward -y): the box slides along the edge where they
# meet.  Motion coordinates: x and the box's three angles (ny - k = 6 - 2).  The controller's
# box is 4 kg, the plant's 6 kg.  Gains as two_puma560_slide.yaml's, K1 = 0.01 per force, but
# epsilon 0.02 on the angles (G = R + epsilon / boundary = 24): against the table and the wall
# the box's turning inertia in r_p is smaller, and 0.05 (G = 30) made the sliding motion
# oscillate at the 1 ms tick (1.17 of s per tick, mac's warning at controller.sliding.R).
# mac simulate: max position error 0.0332 mm, max ZYX angle error 0.0702 mrad, max force
# error 0.0335 N, status 0 on all 2001 ticks.
name: two_puma_edge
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
    surfaces: ["-(z + 0.25)", "-y"]       # the table top z = -0.25 and a wall y = 0 along x
    point: [0, 0, -0.1]
    coordinates: [x, yaw, pitch, roll]
task:
  orientation: zyx
controller:
  formulation: variable_structure
  sliding:
    lambda: [20, 20, 20, 20, 0.01, 0.01]
    R: [300, 20, 20, 20, 3000, 3000]
    epsilon: [1, 0.02, 0.02, 0.02, 1, 1]
    boundary: 0.005
simulate:
  object_pose: [0.55, 0, -0.15, 0, 0, 0]
  q0: [0, 0.7, 3.0, 0, 0.5, 0,  0, 0.7, 3.0, 0, 0.5, 0]
  duration: 2.0
  window: [0.5, 2.0]                    # after the start's force transient
  offset: [0, 0, 0, 0, 10, 5]           # f_nd1 from 10 N and f_nd2 from 5 N ...
  move: [0.05, 0.2, 0, 0, 5, 5]         # ... to 15 N and 10 N, the box 5 cm along x, 0.2 rad of yaw
  move_time: [0.2, 1.5]
  plant:
    object: {mass: 6.0}
