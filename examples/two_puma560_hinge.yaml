# Two PUMA 560 holding a box through hinge grasps: 001's "indistinguished" two-arm chain
# (eq. 32-34): a passive revolute joint between each end effector and the box, so the box
# can turn a little between the tips.  Kutzbach-Grubler: 6 (1 - 2) + 12 + 2 = 8 (001:
# 6 (14 - 1) - 5 * 14 = 8), the box pose (6 outputs) and 2 self-motions, damped in the null
# space (controller.null_damping).  Each hinge angle follows its arm's joints in q (measured,
# like an encoder on the passive joint); its torque is 0: the load distribution gives each
# hinge no moment about its axis (5-D constraint).  Both axes along the box's x, parallel but
# not on one line, so every box rotation stays controllable.
name: two_puma_hinge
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
  grasps:                                 # each arm's tip frame in the box frame
    left:  {xyz: [0, 0.15, 0], rpy: [1.5707963267948966, 0, 0], joint: {axis: [1, 0, 0]}}
    right: {xyz: [0, -0.15, 0], rpy: [-1.5707963267948966, 0, 0], joint: {axis: [1, 0, 0]}}
task:
  orientation: zyx
controller:
  formulation: closed_chain
  poles: {zeta: 1.0, omega_n: 20.0}
  lq: {q: 10000.0, r: 0.01, horizon: null}
  null_damping: 10.0
simulate:
  object_pose: [0.55, 0, -0.15, 0, 0, 0]
  q0: [0, 0.7, 3.0, 0, 0.5, 0, 0,  0, 0.7, 3.0, 0, 0.5, 0, 0]   # IK guess, hinge angles last per arm
  duration: 2.0
  move: [0.05, 0.05, 0.1, 0.2, 0.1, -0.1]
  move_time: [0.0, 1.5]
