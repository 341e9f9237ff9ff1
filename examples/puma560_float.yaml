# The PUMA 560 controller in single precision, for a Cortex-M4F:
#   mac compile examples/puma560_float.yaml --target cortex-m4f
#   mac verify examples/puma560_float.yaml      (reports the torque error against double)
name: puma560f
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
  real: float
