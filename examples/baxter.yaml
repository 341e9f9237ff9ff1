# Rethink Baxter (example-robot-data) holding a box in both 7-DOF arms: a redundant closed
# chain of one URDF's two root -> tip chains (torso -> left_gripper, torso -> right_gripper;
# the head and the grippers' fingers are off both chains and held at zero).
# Kutzbach-Grubler: 6 (1 - 2) + 14 = 8: the box pose (6 outputs) and two elbow self-motions,
# damped in each arm's null space (controller.null_damping, 000 eq. 12).
name: baxter
gravity: [0, 0, -9.81]
arms:
  - name: left
    urdf: package://example-robot-data/robots/baxter_description/urdf/baxter.urdf
    root: torso
    tip: left_gripper
  - name: right
    urdf: package://example-robot-data/robots/baxter_description/urdf/baxter.urdf
    root: torso
    tip: right_gripper
object:
  mass: 2.0
  com: [0, 0, 0]
  inertia: [0.02, 0.015, 0.025, 0, 0, 0]
  grasps:                                 # each gripper frame in the box frame: the grippers
    left:  {xyz: [0, 0.15, 0.05], rpy: [0, 3.141592653589793, 0]}   # point down (z along -z)
    right: {xyz: [0, -0.15, 0.05], rpy: [0, 3.141592653589793, 0]}  # on the box's side edges
task:
  orientation: zyx
controller:
  formulation: closed_chain
  poles: {zeta: 1.0, omega_n: 10.0}
  lq: {q: 100.0, r: 0.01, horizon: null}
  null_damping: 10.0
simulate:
  object_pose: [0.6, 0, 0.0, 0, 0, 0]
  q0: [-0.3, -0.5, -0.5, 1.5, 0.3, 1.0, 0,  0.3, -0.5, 0.5, 1.5, -0.3, 1.0, 0]   # IK guess
  duration: 2.0
  move: [0.05, 0.05, 0.1, 0.2, 0.1, -0.1]
  move_time: [0, 1.5]
