# UFactory xArm7 (7 DOF, example-robot-data), pose of link7 as output: one redundant degree
# of freedom damped in the null space (000, eq. 12); an arm nobody tuned the tick for
# (issue 28's check beside examples/).
name: xarm7
gravity: [0, 0, -9.81]
arms:
  - name: arm
    urdf: package://example-robot-data/robots/xarm_description/urdf/xarm7.urdf
    tip: link7
task:
  orientation: zyx
controller:
  formulation: task_space
  poles: {zeta: 1.0, omega_n: 10.0}
  lq: {q: 100.0, r: 0.01, horizon: null}
  null_damping: 10.0
