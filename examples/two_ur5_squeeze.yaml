# Two UR5s squeezing a box between their tools and carrying it by force coordination (000
# sec. 4, eq. 20-25): each arm has its own wrist sensor and output h_i = W_p p_i + W_F F_i
# (its squeeze force along y, its tip's x, z and orientation), and the two arms are
# linearized as one system. The box is not in the controller: it hangs on the contacts
# (mac.harness.plants.BoxPlant in the tests), and the arms' measured wrenches carry its weight.
name: two_ur5_squeeze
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
task:
  orientation: zyx
  force: [y]              # each arm: x, fy, z, yaw, pitch, roll
environment:              # the box's faces at y = +-0.15075 m, 0.75 mm into each tool (15 N)
  - {arm: left, surface: {point: [0.3, 0.15075, 0.3], normal: [0, 1, 0]}, stiffness: 20000, damping: 30}
  - {arm: right, surface: {point: [0.3, -0.15075, 0.3], normal: [0, -1, 0]}, stiffness: 20000, damping: 30}
sensors:
  - {arm: left, frame: tool0}
  - {arm: right, frame: tool0}
controller:
  formulation: task_space
  poles: {zeta: 1.0, omega_n: 10.0}
  lq: {q: 100.0, r: 0.01, horizon: null}
simulate:
  # the closure of examples/two_ur5.yaml at the object pose [0.3, 0, 0.3, 0, 0, 0]
  q0: [0.452268, -1.140361, 1.899703, -3.900935, -2.023065, -3.141593, -0.916433, -1.140361, 1.899703, -3.900935, -0.654363, 0.0]
  duration: 2.0
  move: [0.05, 0, 0.05, 0, 0, 0,  0.05, 0, 0.05, 0, 0, 0]   # carry 5 cm along x and up
  move_time: [0.2, 1.7]
