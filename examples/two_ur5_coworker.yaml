# Two UR5s as worker and co-worker (001, "distinguished arms", second method): the left arm
# holds a 3 kg box (its mass folded into the arm's dynamics as a payload) and moves it; the
# right arm presses on the box's far face with 15 N, measured by its wrist sensor, while it
# follows the box. The face moves with the left arm's tip (surface.held_by), so the force output
# depends on both arms' joints and the two are linearized as one system; the push's reaction
# on the left arm is cancelled through the right arm's measured wrench (001 eq. 17).
name: two_ur5_coworker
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
    # the box's far face, in the left tool frame (its z along -y world): 0.30 m ahead of the
    # left tool, 0.75 mm into the right tool at the start (15 N)
    surface: {point: [0, 0, 0.30075], normal: [0, 0, 1], held_by: left}
    stiffness: 20000
    damping: 30
sensors:
  - {arm: right, frame: tool0}
controller:
  formulation: task_space
  poles: {zeta: 1.0, omega_n: 10.0}
  lq: {q: 100.0, r: 0.01, horizon: null}
simulate:
  # the closure of examples/two_ur5.yaml at the object pose [0.3, 0, 0.3, 0, 0, 0]
  q0: [0.452268, -1.140361, 1.899703, -3.900935, -2.023065, -3.141593, -0.916433, -1.140361, 1.899703, -3.900935, -0.654363, 0.0]
  duration: 2.0
  move: [0.05, 0, 0.05, 0, 0, 0,  0.05, 0, 0.05, 0, 0, 0]   # the box 5 cm along x and up
  move_time: [0.2, 1.7]
