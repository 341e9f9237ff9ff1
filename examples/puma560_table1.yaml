# Table 1 of seed 001: one PUMA 560 along a quintic straight-line move, dynamic-parameter
# errors 0, +-5, +-10, +-20, +-30 % in the plant, with and without the LQ loop.
#   mac simulate examples/puma560_table1.yaml --table
# Trajectory (the paper does not give its own): from qn with the flange turned by 90 deg,
# q0 = [0, 45, 180, 0, 45, 90] deg (tip at [0.596, -0.150, -0.014] m, ZYX [90, 0, 90] deg,
# away from the Euler-angle singularity), a rest-to-rest quintic (001, eq. 36-38) of
# [+0.2, -0.2, +0.1] m in position and [+0.3, +0.2, -0.2] rad in the ZYX angles over 2 s,
# simulated for 2.5 s with the controller at 1 kHz (zero-order hold) and RK4 at 1 ms.
# The plant's link masses and inertias are the model's times (1 + error).
# Weights: poles zeta = 1, omega_n = 20 rad/s (k1 = 400, k2 = 40); LQ Q = 1e4 I, R = 0.01,
# steady state (gain [677, 961] on [e, e'] per channel, well inside the 1 kHz loop's reach).
name: puma560_t1
gravity: [0, 0, -9.81]
arms:
  - name: arm
    dh: puma560
task:
  orientation: zyx
controller:
  formulation: task_space
  poles: {zeta: 1.0, omega_n: 20.0}
  lq: {q: 10000.0, r: 0.01, horizon: null}
codegen:
  real: double
simulate:
  q0: [0, 45*deg, 180*deg, 0, 45*deg, 90*deg]
  duration: 2.5
  dt: 0.001
  rate: 1000
  move: [0.2, -0.2, 0.1, 0.3, 0.2, -0.2]
  move_time: [0.0, 2.0]
  table: [0, -0.05, 0.05, -0.1, 0.1, -0.2, 0.2, -0.3, 0.3]
