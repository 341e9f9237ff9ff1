# A 7-DOF Franka Panda (example-robot-data) with a pose output: one redundant degree of
# freedom, whose self-motion the null-space term H = -null_damping qd damps (000, eq. 12).
name: panda
gravity: [0, 0, -9.81]
arms:
  - name: arm
    urdf: package://example-robot-data/robots/panda_description/urdf/panda.urdf
    tip: panda_hand
task:
  orientation: zyx
controller:
  formulation: task_space
  poles: {zeta: 1.0, omega_n: 10.0}
  lq: {q: 100.0, r: 0.01, horizon: null}
  null_damping: 10.0
simulate:
  q0: [0.1, -0.6, 0.1, -2.2, 0.1, 1.7, 0.7]
  qd0: [0, 0, 0, 0, 0, 0, 0]
  duration: 2.0
  move: [0.1, -0.1, 0.1, 0.2, 0.1, -0.1]
  move_time: [0, 1.5]
