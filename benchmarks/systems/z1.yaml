# Unitree Z1 (6 DOF, example-robot-data), pose of its last link as output: an arm nobody
# tuned the tick for (issue 28's check beside examples/).
name: z1
gravity: [0, 0, -9.81]
arms:
  - name: arm
    urdf: package://example-robot-data/robots/z1_description/urdf/z1.urdf
    tip: link06
task:
  orientation: zyx
controller:
  formulation: task_space
  poles: {zeta: 1.0, omega_n: 10.0}
  lq: {q: 100.0, r: 0.01, horizon: null}
