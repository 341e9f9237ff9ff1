# One UR5 pressing on a table while it moves along it, without a wrist sensor: hybrid
# position/force control (001 eq. 17-19) with the contact wrench estimated from the joint
# torques it causes, F = (J J')^-1 J tau_s (here J'^-1 tau_s: six joints). The output is x, y,
# fz, yaw, pitch, roll of tool0: fz is the contact force the table exerts on the tool. The
# step's meas is tau_s, the six joint torques due to the contact (N m), J' F.
# ur5_hybrid.yaml is the same system with a wrist sensor at tool0.
name: ur5_hybrid_joint_torques
gravity: [0, 0, -9.81]
arms:
  - name: arm
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    tip: tool0
task:
  orientation: zyx
  force: [z]
environment:
  - arm: arm
    surface: {point: [0.5, 0.1, 0.4323], normal: [0, 0, 1]}  # the table top, z = 0.4323 m
    stiffness: 20000      # N/m
    damping: 30           # N s/m
    force_from: joint_torques  # no wrist sensor: meas is the joint torques tau_s
controller:
  formulation: task_space
  poles: {zeta: 1.0, omega_n: 10.0}
  lq: {q: 100.0, r: 0.01, horizon: null}
simulate:
  q0: [0, -1.57, 1.57, -1.57, -1.57, 0]
  duration: 3.0
  move: [0, 0.1, 5, 0, 0, 0]     # from about 10 N (0.5 mm in) to 15 N while sliding 10 cm along y
  move_time: [0.5, 2.5]
