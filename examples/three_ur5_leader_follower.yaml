# Three UR5 arms in leader/follower mode (001, "coordinated control of distinguished arms",
# eq. 24-31, Fig. 3 loop 1), one leader and two followers: the bases of examples/three_ur5.yaml
# (a circle of radius 0.75 m at 0, 120 and 240 deg, each facing the centre), the tools
# pointing down at radius 0.2 m around [0, 0, 0.35] (where three_ur5's plate is gripped), with
# no plate: every arm is linearized and decoupled on its own.  Arm a (the leader) tracks the
# references with its PD and LQ loops; b and c (the followers) track a's measured tip pose
# plus each one's own offset with the optimal coordinator on its relative error.
#   mac simulate examples/three_ur5_leader_follower.yaml
# The offsets are the tips' relative pose at the start, componentwise in output coordinates
# (x, y, z, then ZYX angles, the yaw's wrapped): b's tip is 0.3 m behind a's along x, 0.173 m
# along +y, its yaw 2 pi / 3 more; c's the mirror image.  The joints are the IK solution of
# that layout (the same for all three arms, by symmetry), the followers' 0.01-0.02 rad off it
# (about 1 cm and 0.02 rad off their targets).  The move: 10 cm along x, 5 cm up and 0.2 rad
# of yaw over 2 s; the followers translate with the leader and turn their tools by the same
# yaw, each about its own tip.  PD, LQ loop and coordinator as two_ur5_leader_follower.yaml's.
name: three_ur5_lf
gravity: [0, 0, -9.81]
arms:
  - name: a
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    tip: tool0
    base: {xyz: [0.75, 0, 0], rpy: [0, 0, 3.141592653589793]}
  - name: b
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    tip: tool0
    base: {xyz: [-0.375, 0.649519052838329, 0], rpy: [0, 0, -1.0471975511965976]}
  - name: c
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    tip: tool0
    base: {xyz: [-0.375, -0.649519052838329, 0], rpy: [0, 0, 1.0471975511965976]}
task:
  orientation: zyx
controller:
  formulation: leader_follower
  leader: a
  # b's d, then c's (file order)
  offset: [-0.3, 0.17320508075688773, 0, 2.0943951023931953, 0, 0,
           -0.3, -0.17320508075688773, 0, -2.0943951023931953, 0, 0]
  poles: {zeta: 1.0, omega_n: 10.0}
  lq: {q: 1000, r: 0.01, horizon: null}
  coordinator: {q: 1000, r: 0.01, horizon: null}
simulate:
  q0: [-0.199781, -1.429346, 1.62853, -1.76998, -1.570796, -0.199781,
       -0.189781, -1.439346, 1.63853, -1.74998, -1.580796, -0.189781,
       -0.209781, -1.419346, 1.61853, -1.75998, -1.560796, -0.219781]
  duration: 2.5
  move: [0.1, 0, 0.05, 0.2, 0, 0]
  move_time: [0, 2]
