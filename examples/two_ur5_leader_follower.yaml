# Two UR5 arms side by side in leader/follower mode (001, "coordinated control of
# distinguished arms", eq. 24-31, Fig. 3 loop 1): each arm is linearized and decoupled on its
# own; the left arm (the leader) tracks the references with its PD and LQ loops, the right arm
# (the follower) tracks the left arm's measured tip pose plus the offset with the optimal
# coordinator on the relative error.
#   mac simulate examples/two_ur5_leader_follower.yaml
# The arms stand 0.8 m apart along y; the follower's tip is held 0.8 m from the leader's
# along -y (offset), with the same orientation: both start in the same joint configuration,
# the follower's joints 0.01-0.02 rad off it (about 1 cm and 0.02 rad off its target).  The
# move: 10 cm along x, 5 cm up and 0.2 rad of yaw over 2 s.  PD poles at 10 rad/s; the LQ
# loop and the coordinator with Q = 1000 I, R = 0.01 (steady state: gains [232, 298] on
# [e, e'], closed-loop poles -1.05 and -317 /s; a constant disturbance's error cut 3.3x).
name: two_ur5_lf
gravity: [0, 0, -9.81]
arms:
  - name: left
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    base: {xyz: [0, 0.4, 0]}
    tip: tool0
  - name: right
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    base: {xyz: [0, -0.4, 0]}
    tip: tool0
task:
  orientation: zyx
controller:
  formulation: leader_follower
  leader: left
  offset: [0, -0.8, 0, 0, 0, 0]
  poles: {zeta: 1.0, omega_n: 10.0}
  lq: {q: 1000, r: 0.01, horizon: null}
  coordinator: {q: 1000, r: 0.01, horizon: null}
simulate:
  q0: [0.3, -1.2, 1.5, -0.8, 1.2, 0.4, 0.31, -1.21, 1.51, -0.78, 1.19, 0.41]
  duration: 2.5
  move: [0.1, 0, 0.05, 0.2, 0, 0]
  move_time: [0, 2]
