# Table 1 of seed 001 (Bejczy & Tarn): one PUMA 560 along a planned trajectory, plant
# dynamic-parameter errors 0, +-5, +-10, +-20, +-30 %, with and without the LQ loop.
#   mac simulate examples/puma560_table1.yaml --table       (the table beside the paper)
#   python benchmarks/paper_tables.py                       (re-fit the unknowns, then the table)
#   python benchmarks/paper_tables.py --readings            (every reading tried, side by side)
# This is reading D of docs/verification.md (every nonzero cell within 1.13x of the paper's, the
# 0 % column not matched: 0.62x in position, 1.36x in velocity).  What the paper says, and how
# it is set up here:
# * "PUMA 560 robot arms restricted to the motions of the first three joints": the built-in
#   puma560_3dof (Corke & Armstrong-Helouvry 1994, links 3-6 one body, wrist locked at 0), the
#   wrist centre's position as the output (orientation: none).
# * "the load in the robot hand and dynamic projection functions [D, E, G] are different
#   from the nominal values by a given percent": a run's error p scales every link mass and
#   inertia of the plant, the hand load's too, by (1 + p) (mac's perturbation).
#   Nominal hand load (assumed): 2.5 kg, the PUMA 560's rated payload, at the wrist centre.
# * the sign (assumed, mac.harness.paper.PLUS_P = -1): the paper's "+p" column is the plant
#   x (1 - p), the nominal model p above the real arm; simulate.table lists the plant's errors
#   in the paper's column order (+5 % is the paper's -5 %).  The paper's -p velocity cells are
#   the larger ones (0.099 against 0.084 mm/s), as mac's runs of the heavier plant are; the
#   other sign gives the opposite (reading E, 1.32x), the exact nominal / (1 + p) breaks the
#   sign symmetry of the position cells (reading F, 1.6x).
# * "the initial conditions are set away from the trajectory": the reference starts 1 cm
#   (x) off the arm (offset, assumed); the arm converges during a 10 s hold (assumed), then
#   the trajectory runs and the table's max errors are taken along it (window), not over
#   the convergence (a max over it would be the offset itself in every column).
# * the trajectory: a quintic straight line (001 eq. 36-37, path assumed) from the wrist centre
#   at qn = [0, 45, 180] deg ([0.596, -0.150, -0.014] m) to its place with the waist turned by
#   90 deg ([0.150, 0.596, -0.014] m), 1.05 m, sigma_min / sigma_max of dy/dq >= 0.38 along it.
#   Its time is blank in the scan: 3.2 s, fitted on the relation the paper prints between its
#   velocity and position errors ((0.54 + 0.53 + 1.81 + 1.82) / (1.37 + 1.37 + 4.64 + 4.65) =
#   0.391 /s at +-30 %; |d'| / |d| of the disturbance, the trajectory's, not the gains'), not
#   Table 2's 6 s (0.21 /s).
# * "the available control torque ... set lower than the assumed nominal value by a given
#   percent": not applied (simulate.torque_scale 1).  The paper's next paragraph says the
#   errors stay very small as long as the available torque exceeds the required one, i.e. it
#   acts as a limit the runs of Table 1 did not reach; as a gain tied to the column it would
#   cancel the mass error of the -p columns exactly (1 - |p|) or break the sign symmetry of
#   the paper's position errors (1 - p).  torque_scale is there for such runs.
# * poles: zeta = 1 (assumed, critical damping); omega_n = 24.9 rad/s from the relation the
#   paper prints between its position errors and the parameter error (linear, p |J M^-1 g| /
#   omega_n^2 without LQ: mac's +-30 % no-LQ cells equal to its 4.64, 4.65 mm; one number for
#   the row, benchmarks/paper_tables.py).  On the 0 % column: the control rate (zero-order
#   hold, RK4 dt = 1 ms; 166.7 Hz, its no-LQ cells) and the LQ weights q, q_rate (R = 1,
#   steady-state Riccati, 001 eq. 16; its ratios LQ / no LQ, 0.30 and 0.45).  The hold cannot
#   meet the 0 % column at this trajectory time (its velocity / position is 2.9 /s or more
#   over omega_n 10-30 rad/s and 50-1000 Hz, 4.3 /s here, the paper's 2.0 /s); fitting omega_n
#   there too gives 12.6 rad/s and every other cell 3.9-4.9x off (reading C).  Every cell but the +-30 % no-LQ position pair (the
#   omega_n relation) and the velocity / position ratio is a prediction.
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
