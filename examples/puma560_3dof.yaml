# The PUMA 560 of seed 001's simulations: its first three joints (built-in puma560_3dof: the
# wrist locked at 0, links 3-6 one body), the wrist centre's position as the output.
#   mac verify examples/puma560_3dof.yaml
#   mac simulate examples/puma560_3dof.yaml
name: puma560_3dof
gravity: [0, 0, -9.81]
arms:
  - name: arm
    dh: puma560_3dof
    tool: {xyz: [0, 0, 0.4318]}   # the wrist centre, on joint 4's axis
task:
  orientation: none
controller:
  formulation: task_space
  poles: {zeta: 1.0, omega_n: 20.0}
  lq: {q: 1.0e+4, r: 0.01, horizon: null}
codegen:
  real: double
simulate:
  q0: [0, 45*deg, 180*deg]
  duration: 2.0
  move: [0.1, -0.1, 0.1]
  move_time: [0.0, 1.5]
