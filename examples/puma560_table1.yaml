# Table 1 of seed 001 (Bejczy & Tarn): one PUMA 560 along a planned trajectory, plant
# dynamic-parameter errors 0, +-5, +-10, +-20, +-30 %, with and without the LQ loop.
#   mac simulate examples/puma560_table1.yaml --table       (the table beside the paper)
#   python benchmarks/paper_tables.py                       (re-fit the unknowns, then the table)
# What the paper says, and how it is set up here:
# * "PUMA 560 robot arms restricted to the motions of the first three joints": the built-in
#   puma560_3dof (Corke & Armstrong-Helouvry 1994, links 3-6 one body, wrist locked at 0), the
#   wrist centre's position as the output (orientation: none).
# * "the load in the robot hand and dynamic projection functions [D, E, G] are different
#   from the nominal values by a given percent": the column's error scales every link mass
#   and inertia of the plant, the hand load's too, by (1 + error) (mac's perturbation).
#   Nominal hand load (assumed): 2.5 kg, the PUMA 560's rated payload, at the wrist centre.
# * "the initial conditions are set away from the trajectory": the reference starts 1 cm
#   (x) off the arm (offset, assumed); the arm converges during a 10 s hold (assumed), then
#   the trajectory runs and the table's max errors are taken along it (window), not over
#   the convergence (a max over it would be the offset itself in every column).
# * the trajectory (not given; "TOTAL TRAJECTORY TIME" of Table 2 is 6 s, assumed here too):
#   a quintic straight line (001 eq. 36-37) from the wrist centre at qn = [0, 45, 180] deg
#   ([0.596, -0.150, -0.014] m) to its place with the waist turned by 90 deg
#   ([0.150, 0.596, -0.014] m), 1.05 m in 6 s, sigma_min / sigma_max of dy/dq >= 0.38 along it.
# * "the available control torque ... set lower than the assumed nominal value by a given
#   percent": not applied (simulate.torque_scale 1).  The paper's next paragraph says the
#   errors stay very small as long as the available torque exceeds the required one, i.e. it
#   acts as a limit the runs of Table 1 did not reach; as a gain tied to the column it would
#   cancel the mass error of the -p columns exactly (1 - |p|) or break the sign symmetry of
#   the paper's position errors (1 - p).  torque_scale is there for such runs.
# * poles: zeta = 1 (assumed, critical damping); omega_n, the control rate (zero-order hold,
#   RK4 dt = 1 ms) and the LQ weights q, q_rate (R = 1, steady-state Riccati, 001 eq. 16) are
#   fitted on the 0 % column only (benchmarks/paper_tables.py): omega_n and the rate on the
#   column without LQ, then q and q_rate on the column with LQ.  Every other column is a
#   prediction.
name: puma560_t1
gravity: [0, 0, -9.81]
arms:
  - name: arm
    dh: puma560_3dof
    tool: {xyz: [0, 0, 0.4318]}              # the wrist centre, on joint 4's axis
    payload: {mass: 2.5, com: [0, 0, 0]}     # the hand load (rated payload), at the wrist centre
task:
  orientation: none
controller:
  formulation: task_space
  poles: {zeta: 1.0, omega_n: 24.9}          # omega_n from the position error per parameter error
  lq: {q: 3.2e+6, q_rate: 1.4e+4, r: 1.0, horizon: null}   # q, q_rate fitted on the 0 % column
codegen:
  real: double
simulate:
  q0: [0, 45*deg, 180*deg]
  offset: [0.01, 0, 0]
  move: [-0.44625315, 0.74635315, 0]
  move_time: [10.0, 13.2]
  duration: 13.2
  window: [10.0, 13.2]
  dt: 0.001
  rate: 166.66666666666666                   # 1 / (6 dt), fitted on the 0 % column
  table: [0, 0.05, -0.05, 0.1, -0.1, 0.2, -0.2, 0.3, -0.3]
