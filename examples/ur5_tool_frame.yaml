# One UR5 pressing along its tool's axis on a table while it slides and tilts the tool:
# hybrid position/force control in a task frame carried by the tool (000 sec. 4, eq. 20-25;
# 001 eq. 17-19). task.frame.fixed_to: tool puts the frame F in tool0's frame, turned by pi about
# its x so that F's z points back up the tool (out of the table when the tool points down).
# The output is x, y of F's origin (the world position of tool0's origin), fz the force the
# table exerts on the tool along F's z, (e_z(q) . n) k d, measured by a wrist sensor at
# tool0, and the ZYX yaw, pitch, roll of F's world rotation. The move slides 10 cm along y,
# raises fz from about 10 N to 15 N and tilts the tool 0.2 rad (pitch): the normal force is
# then fz / cos(tilt), 15.3 N at the end.
# mac simulate examples/ur5_tool_frame.yaml (Python loop, 1 kHz, Pinocchio contact plant):
#   max position error 0.00216 mm, max ZYX angle error 0.00581 mrad, max force error 0.0674 N
#   (final 0.0226 N), contact force 10.3 to 15.6 N, status 0 on all 3001 ticks. On the
#   MuJoCo plant (mac.harness.mujoco_plant.simulate_mujoco, the same reference): max position
#   error 0.00216 mm, max ZYX angle error 0.0058 mrad, max force error 0.067 N, status 0.
#   The compiled loop runs the tool frame too (mac simulate takes it).
name: ur5_tool_frame
gravity: [0, 0, -9.81]
arms:
  - name: arm
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    tip: tool0
task:
  orientation: zyx
  force: [z]                            # along F's z: the tool's axis, turning with it
  frame: {fixed_to: tool, rpy: [pi, 0, 0]}    # F in tool0's frame
environment:
  - arm: arm
    surface: {point: [0.5, 0.1, 0.4323], normal: [0, 0, 1]}  # the table top, z = 0.4323 m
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
  move: [0, 0.1, 5, 0, 0.2, 0]   # 10 cm along y, fz +5 N, pitch +0.2 rad
  move_time: [0.5, 2.5]
