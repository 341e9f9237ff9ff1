# Two PUMA 560 sliding a box on a table (issue 15, spatial): 002's variable-structure law in
# world coordinates.  The box of two_puma560.yaml rests with its bottom face (0.1 m below its
# centre) on the table top z = -0.25 m: Phi = -(z + 0.25) at that point, so f_n > 0 presses the
# box down onto the table.  Motion coordinates: the box's x, y and its three angles (the table
# lets it turn about z, and the law holds pitch and roll at their references).  The controller's
# box is 4 kg, the plant's 6 kg.  Gains: 002's lambda and its force K1 = 0.01 (K1 m_n = 0.15 with
# the chain's 15 kg along the normal); R and epsilon lowered on the angles, whose inertias are
# 0.2-0.4 kg m^2 at the start: a 1 ms tick closes R dt / I below 2 only (mac checks this at
# compile time, controller.sliding.R).
name: two_puma_slide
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
  formulation: variable_structure
  sliding:
    lambda: [20, 20, 20, 20, 20, 0.01]
    R: [300, 300, 20, 20, 20, 3000]
    epsilon: [1, 1, 0.05, 0.05, 0.05, 1]
    boundary: 0.005
simulate:
  object_pose: [0.55, 0, -0.15, 0, 0, 0]
  q0: [0, 0.7, 3.0, 0, 0.5, 0,  0, 0.7, 3.0, 0, 0.5, 0]
  duration: 2.0
  window: [0.5, 2.0]                    # after the start's force transient
  offset: [0, 0, 0, 0, 0, 10]           # f_nd from 10 N ...
  move: [0.05, 0.05, 0.2, 0, 0, 5]      # ... to 15 N, the box 5 cm along x and y, 0.2 rad of yaw
  move_time: [0.2, 1.5]
  plant:
    object: {mass: 6.0}
