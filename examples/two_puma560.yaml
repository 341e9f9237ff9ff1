# Two PUMA 560 holding a box as one closed kinematic chain (seed 000, section 3; seed 001,
# "Coordinated control of indistinguished arms"): the output is the box pose, the inputs are
# all twelve joint torques.  Kutzbach-Grubler: 6 (1 - 2) + 12 = 6 degrees of freedom.
name: two_puma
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
  inertia: [0.05, 0.03, 0.06, 0, 0, 0]   # 0.3 x 0.3 x 0.2 m box, kg m^2 about its centre
  grasps:                                 # each arm's tip frame in the box frame
    left:  {xyz: [0, 0.15, 0], rpy: [1.5707963267948966, 0, 0]}    # tool z along -y
    right: {xyz: [0, -0.15, 0], rpy: [-1.5707963267948966, 0, 0]}  # tool z along +y
task:
  orientation: zyx
controller:
  formulation: closed_chain
  poles: {zeta: 1.0, omega_n: 20.0}
  lq: {q: 10000.0, r: 0.01, horizon: null}   # as in puma560_table1.yaml: LQ gain [677, 961]
  load_weights: 1.0
  internal_wrench: {left: [0, 0, 0, 0, 0, 0], right: [0, 0, 0, 0, 0, 0]}
simulate:
  object_pose: [0.55, 0, -0.15, 0, 0, 0]   # box at the start: x, y, z, yaw, pitch, roll
  q0: [0, 0.7, 3.0, 0, 0.5, 0,  0, 0.7, 3.0, 0, 0.5, 0]   # initial guess of the closure IK
  duration: 2.0
  dt: 0.001
  rate: 1000
  move: [0.05, 0.05, 0.1, 0.2, 0.1, -0.1]
  move_time: [0.0, 1.5]
  table: [0, -0.1, 0.1, -0.2, 0.2, -0.3, 0.3]
