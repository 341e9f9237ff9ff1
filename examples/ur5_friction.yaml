# One UR5 (example-robot-data) whose joints have viscous and Coulomb friction, which the law
# compensates: its torque adds b qd + fc tanh(qd / 0.05 rad/s) per joint, the smoothed model
# the plants apply.  The Coulomb levels are a few N m on the big joints, less on the wrist:
# the tanh's slope fc / (0.05 I) stays below 250 /s on the lightest joint (I = 0.017 kg m^2),
# far inside the 1 ms RK4's limit of 2,800 /s.  `mac campaign --viscous B --coulomb F` draws
# friction the controller does not know (docs/robustness.md, "Joint friction").
name: ur5_friction
gravity: [0, 0, -9.81]
arms:
  - name: arm
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    tip: tool0
    friction:
      viscous: [1.0, 1.0, 0.5, 0.2, 0.2, 0.1]
      coulomb: [3.0, 3.0, 2.0, 1.0, 1.0, 0.2]
task:
  orientation: zyx
controller:
  formulation: task_space
  poles: {zeta: 1.0, omega_n: 10.0}
  lq: {q: 100.0, r: 0.01, horizon: null}
