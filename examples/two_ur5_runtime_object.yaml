# examples/two_ur5.yaml's two UR5 holding a box, whose mass and inertia are runtime parameters
# (codegen.runtime_parameters): compiled with the 3 kg box of the file, set to another box at
# run time (<name>_set_params, ctrl.params) without recompiling; the object's dynamics (Mo, bo)
# and the load distribution follow on the next tick.  The left arm's payload (a tool between
# its flange and the grasp; none in the file) and the poles are runtime parameters too: the
# steady LQ loop stays on, its gain solved again for the set poles (a closed form of the
# Riccati equation; a finite horizon's table would be integrated at compile time).
# Kutzbach-Grubler: 6 (1 - 2) + 12 = 6.
name: two_ur5_ro
gravity: [0, 0, -9.81]
arms:
  - name: left
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    tip: tool0
    base: {xyz: [0, 0.6, 0], rpy: [0, 0, -1.5707963267948966]}
  - name: right
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    tip: tool0
    base: {xyz: [0, -0.6, 0], rpy: [0, 0, 1.5707963267948966]}
object:
  mass: 3.0
  com: [0, 0, 0]
  inertia: [0.03, 0.02, 0.04, 0, 0, 0]
  grasps:
    left:  {xyz: [0, 0.15, 0], rpy: [1.5707963267948966, 0, 0]}    # tool z along -y
    right: {xyz: [0, -0.15, 0], rpy: [-1.5707963267948966, 0, 0]}  # tool z along +y
task:
  orientation: zyx
controller:
  formulation: closed_chain
  poles: {zeta: 1.0, omega_n: 10.0}
  lq: {q: 100.0, r: 0.01, horizon: null}
simulate:
  object_pose: [0.3, 0, 0.3, 0, 0, 0]
  q0: [1.57, -2.0, 1.5, -2.0, -1.57, 0,  1.57, -2.0, 1.5, -2.0, -1.57, 0]   # IK guess
  duration: 2.0
  move: [0.05, 0.05, 0.1, 0.2, 0.1, -0.1]
  move_time: [0, 1.5]
codegen:
  runtime_parameters: [object.mass, object.inertia, arms.left.payload, controller.poles]
