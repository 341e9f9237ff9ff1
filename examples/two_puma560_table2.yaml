# Table 2 of seed 001 (Bejczy & Tarn): two PUMA 560 arms in leader/follower mode (001 eq.
# 24-31, Fig. 3 loop 1), plant parameter errors of arm a / arm b 0/0, +10/+10, -10/+10,
# -20/+20, +30/+30 %, max relative position and velocity errors with and without the optimal
# coordinator.
#   mac simulate examples/two_puma560_table2.yaml --table      (the table beside the paper)
#   mac report examples/two_puma560_table2.yaml                 (the same in the HTML report)
#   python benchmarks/paper_tables.py --table 2 --readings      (both readings side by side)
# What the paper says, and how it is set up here (Table 1's setup for each arm, its reading A
# of docs/verification.md: the 6 s trajectory Table 2 prints and the gains fitted on Table 1's
# 0 % column; examples/puma560_table1.yaml has since moved to reading D):
# * two PUMA 560 "restricted to the motions of the first three joints": two puma560_3dof
#   arms, each with Table 1's 2.5 kg hand load at the wrist centre and the wrist centre's
#   position as the output.
# * the leader (a) tracks Table 1's trajectory: the 1 cm initial offset, the 10 s hold and
#   the 6 s quintic straight line (Table 2's "total trajectory time 6 s") with the waist
#   turned by 90 deg; the errors are taken along it (window).
# * Table 1's reading A design for both arms (001 eq. 27: "the same constant parameter
#   values"): the poles (zeta = 1, omega_n = 19.7 rad/s), the 83.3 Hz control rate and the
#   leader's LQ weights.  (Reading D's gains, omega_n 24.9 rad/s, 166.7 Hz, LQ 3.2e6 / 1.4e4,
#   with the 6 s Table 2 prints: position cells 0.85-0.96x, velocity cells 0.48-0.78x; not kept.)
# * the reading of Fig. 3 (follower: plan): the follower's target is the leader's *plan*, its
#   desired output plus the offset d, with its derivatives; its PD acts on its own tracking
#   error and the optimal coordinator (loop 1, the only loop the paper simulates) on the
#   measured relative error y_b - y_a - d.  The follower's uncancelled gravity error then does
#   not cancel the leader's (which the leader's LQ loop cuts), so opposite-sign columns err
#   about (1 + 0.29) / (1 - 0.29) = 1.8x the same-sign ones, as the paper's do.
# * assumed: the coordinator's weights are the leader's LQ weights (Table 1's reading A fit, Q =
#   diag(1.6e6, 1.8), R = 1, steady state, 001 eq. 30-31 written as eq. 14); nothing is fitted
#   on Table 2 (they meet its 0/0 coordinated position cell: 0.00797 mm against 0.008).
# * the follower (b), not described by the paper (assumed, kept from the measured reading): it
#   faces the leader across the work space, base at [1.0, 0.5, 0] turned by 180 deg about z,
#   holding its wrist centre 0.3 m from the leader's along x (offset d), e.g. the two ends of a
#   0.3 m object.  Its joints start on that target; along the move it turns its waist from 94
#   to 6 deg (the leader 0 to 90 deg), sigma_min / sigma_max of its dy/dq >= 0.33.
# * a column's errors scale every link mass and inertia of that arm's plant (its hand load
#   too) by (1 + error); the available torque is not lowered (Table 1's reading).
# * the other reading, follower: measured (the follower on the leader's measured output, with
#   the coordinator fitted on the 0/0 column: q = 2e5, q_rate = 26), is
#   mac.harness.paper.MEASURED_READING; it misses the opposite-sign columns by up to 4.33x.
name: puma560_t2
gravity: [0, 0, -9.81]
arms:
  - name: a
    dh: puma560_3dof
    tool: {xyz: [0, 0, 0.4318]}              # the wrist centre, on joint 4's axis
    payload: {mass: 2.5, com: [0, 0, 0]}     # the hand load (rated payload), at the wrist centre
  - name: b
    dh: puma560_3dof
    base: {xyz: [1.0, 0.5, 0], rpy: [0, 0, pi]}
    tool: {xyz: [0, 0, 0.4318]}
    payload: {mass: 2.5, com: [0, 0, 0]}
task:
  orientation: none
controller:
  formulation: leader_follower
  leader: a
  follower: plan                             # 001 Fig. 3: the follower on the leader's plan
  offset: [0.3, 0, 0]
  poles: {zeta: 1.0, omega_n: 19.7}          # Table 1's reading A fit
  lq: {q: 1.6e+6, q_rate: 1.8, r: 1.0, horizon: null}   # Table 1's reading A fit
  coordinator: {q: 1.6e+6, q_rate: 1.8, r: 1.0, horizon: null}   # the leader's LQ weights (assumed)
codegen:
  real: double
simulate:
  q0: [0, 45*deg, 180*deg, 1.642576, 0.712933, 3.289716]
  offset: [0.01, 0, 0]
  move: [-0.44625315, 0.74635315, 0]
  move_time: [10.0, 16.0]
  duration: 16.0
  window: [10.0, 16.0]
  dt: 0.001
  rate: 83.33333333333333                    # 1 / (12 dt), Table 1's reading A fit
  table: [[0, 0], [0.1, 0.1], [-0.1, 0.1], [-0.2, 0.2], [0.3, 0.3]]
