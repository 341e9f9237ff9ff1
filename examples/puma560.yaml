# One PUMA 560 (standard DH, Corke & Armstrong-Helouvry 1994) with a pose output.
name: puma560
gravity: [0, 0, -9.81]
arms:
  - name: arm
    dh: puma560
task:
  orientation: zyx
controller:
  formulation: task_space
  poles: {zeta: 1.0, omega_n: 10.0}
  lq: {q: 100.0, r: 0.01, horizon: null}
codegen:
  real: double
