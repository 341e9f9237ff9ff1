# One UR5 pressing on a tilted table while it slides along it: hybrid position/force control
# in a task frame (000 sec. 4, eq. 20-25; 001 eq. 17-19). The table is tilted 0.2 rad about
# the world's x axis; task.frame has its z along the table's normal and its x, y in the table,
# so the output is x, y, fz, yaw, pitch, roll of tool0 *in the task frame*: x, y the tip's
# place on the table, fz the force the table exerts on the tool along its normal (a wrist
# sensor at tool0), the angles those of the tool relative to the table.
# Measured (3 s at 1 kHz), max errors on Pinocchio (`mac simulate`, compiled or Python loop)
# and on MuJoCo (`--plant mujoco`): position 0.00242 mm and 0.00242 mm, force 0.122 N and
# 0.122 N (final 0.0403 N on both).
name: ur5_task_frame
gravity: [0, 0, -9.81]
arms:
  - name: arm
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    tip: tool0
task:
  orientation: zyx
  force: [z]                                   # along task.frame's z: the table's normal
  frame: {xyz: [0.48717, 0.10912, 0.43227], rpy: [0.2, 0, 0]}
environment:
  - arm: arm
    # the table: the frame's origin, normal Rx(0.2) e_z; the tool starts 0.5 mm in (about 10 N)
    surface: {point: [0.48717, 0.10912, 0.43227], normal: [0, -0.19866933079506122, 0.9800665778412416]}
    stiffness: 20000      # N/m
    damping: 30           # N s/m
sensors:
  - arm: arm
    frame: tool0
controller:
  formulation: task_space
  poles: {zeta: 1.0, omega_n: 10.0}
  lq: {q: 100.0, r: 0.01, horizon: null}
simulate:
  q0: [0, -1.57, 1.57, -1.57, -1.57, 0]
  duration: 3.0
  move: [0, 0.1, 10, 0, 0, 0]    # up the slope 10 cm along the table's y, from about 10 N to 20 N
  move_time: [0.5, 2.5]
