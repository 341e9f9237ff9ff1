# One UR5 pressing a flat tool face onto a tilted table with 20 N while it slides along it,
# holding both tilt moments at 0: hybrid position/force control in a task frame with a
# compliant face contact (000 sec. 4, eq. 20-25; 001 eq. 17-19). The table is tilted 0.2 rad
# about the world's x axis; task.frame has its z along the table's normal. The tool's face, 5 by
# 5 cm, starts flush with the table and 0.5 mm into it (about 10 N). The output is x, y (the
# tip's place on the table), fz (the force along the normal), yaw (about the normal), my, mx
# (the table's moments on the face about the frame's y and x, N m), all in the task frame.
# Measured (`mac simulate examples/ur5_face.yaml`, 3 s at 1 kHz), max errors on Pinocchio's
# ContactPlant: force 0.123 N, moment 3.29e-05 N m, position 0.00236 mm; on MuJoCo
# (`--plant mujoco`: the face as four spheres at its Gauss points, MuJoCo's contact solver and
# sensor): force 0.123 N, moment 3.29e-05 N m, position 0.00236 mm, the two runs within
# 5.0e-3 N, 1.4e-6 N m and 2.8e-8 m of each other sample by sample (docs/laws/hybrid.md).
name: ur5_face
gravity: [0, 0, -9.81]
arms:
  - name: arm
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    tip: tool0
task:
  orientation: zyx
  force: [z, mx, my]                           # y = [x, y, fz, yaw, my, mx] in task.frame
  frame: {xyz: [0.48717, 0.10912, 0.43227], rpy: [0.2, 0, 0]}
environment:
  - arm: arm
    surface: {point: [0.48717, 0.10912, 0.43227], normal: [0, -0.19866933079506122, 0.9800665778412416]}
    stiffness: 20000      # N/m
    damping: 30           # N s/m
    face: {size: [0.05, 0.05]}   # tilt stiffness k a^2 / 12 = 4.17 N m/rad about each axis
sensors:
  - arm: arm
    frame: tool0
controller:
  formulation: task_space
  poles: {zeta: 1.0, omega_n: 10.0}
  lq: {q: 100.0, r: 0.01, horizon: null}
simulate:
  # the tool flush with the table, its centre 0.5 mm in at the frame's origin
  q0: [-0.033533309892, -1.578123136878, 1.580837977546, -1.566715007526, -1.370910286781, -0.034214811826]
  duration: 3.0
  move: [0, 0.1, 10, 0, 0, 0]    # up the slope 10 cm along the table's y, 10 N to 20 N, moments 0
  move_time: [0.5, 2.5]
