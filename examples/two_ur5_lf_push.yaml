# Two UR5s in leader/follower mode with force feedback at the follower's hand (001 Fig. 3,
# loops 1 and 2): the left arm (the leader) holds a 3 kg box and moves it along the planned
# trajectory; the right arm (the follower) presses on the box's far face with 15 N, measured
# by its wrist sensor, while its other outputs follow the leader's measured tip pose plus the
# offset with the optimal coordinator.  The geometry is examples/two_ur5_coworker.yaml's.
#   mac simulate examples/two_ur5_lf_push.yaml
# The follower's y output is the contact force n_y k d (the face's normal is -y in the world:
# n_y = -1, so a 15 N push reads -15); its offset entry is that force's constant target, N.
# The other offsets are the tips' relative pose at the start: the follower's tool faces the
# leader's (roll differs by pi).
name: two_ur5_lf_push
gravity: [0, 0, -9.81]
arms:
  - name: left
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    tip: tool0
    base: {xyz: [0, 0.6, 0], rpy: [0, 0, -1.5707963267948966]}
    payload: {mass: 3.0, com: [0, 0, 0.15], inertia: [0.02, 0.04, 0.03]}   # the box, 0.3 m long
  - name: right
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    tip: tool0
    base: {xyz: [0, -0.6, 0], rpy: [0, 0, 1.5707963267948966]}
task:
  orientation: zyx
  force: {right: [y]}     # right: x, fy, z, yaw, pitch, roll
environment:
  - arm: right
    # the box's far face, in the left tool frame: 0.30 m ahead of it, 0.75 mm into the right
    # tool at the start (15 N)
    surface: {point: [0, 0, 0.30075], normal: [0, 0, 1], held_by: left}
    stiffness: 20000
    damping: 30
sensors:
  - {arm: right, frame: tool0}
controller:
  formulation: leader_follower
  leader: left
  offset: [0, -15, 0, 0, 0, -pi]
  poles: {zeta: 1.0, omega_n: 10.0}
  lq: {q: 1000, r: 0.01, horizon: null}
  coordinator: {q: 1000, r: 0.01, horizon: null}
simulate:
  # the closure of examples/two_ur5.yaml at the object pose [0.3, 0, 0.3, 0, 0, 0]
  q0: [0.452268, -1.140361, 1.899703, -3.900935, -2.023065, -3.141593, -0.916433, -1.140361, 1.899703, -3.900935, -0.654363, 0.0]
  duration: 2.0
  move: [0.05, 0, 0.05, 0, 0, 0]   # the box 5 cm along x and up
  move_time: [0.2, 1.7]
