# Table 2 of seed 001 (Bejczy & Tarn): two PUMA 560 arms in leader/follower mode (001 eq.
# 24-31, Fig. 3 loop 1), plant parameter errors of arm a / arm b 0/0, +10/+10, -10/+10,
# -20/+20, +30/+30 %, max relative position and velocity errors with and without the optimal
# coordinator.
#   mac simulate examples/two_puma560_table2.yaml --table      (the table beside the paper)
#   mac report examples/two_puma560_table2.yaml                 (the same in the HTML report)
#   python benchmarks/paper_tables.py --table 2 --readings      (every reading tried, side by side)
# This is reading plan-D-back of docs/verification.md (mac.harness.paper.READINGS2): every
# nonzero cell within 1.42x of the paper's, nothing fitted on Table 2; its 0/0 column is not
# matched (0.40-0.67x).  What the paper says, and how it is set up here (Table 1's kept reading
# D, examples/puma560_table1.yaml, carried over wherever Table 2 prints nothing of its own):
# * two PUMA 560 "restricted to the motions of the first three joints": two puma560_3dof
#   arms, each with Table 1's 2.5 kg hand load at the wrist centre and the wrist centre's
#   position as the output.
# * Table 1's reading D design for both arms (001 eq. 27: "the same constant parameter
#   values"): the poles (zeta = 1, omega_n = 24.9 rad/s), the 166.7 Hz control rate and the
#   LQ weights (q = 3.2e6, q_rate = 1.4e4, R = 1).
# * the sign (Table 1's, mac.harness.paper.PLUS_P = -1): the paper's column "+p" is the plant
#   x (1 - p); simulate.table lists the plant's errors (a, b) in the paper's column order
#   (the paper's -10/+10 is the plant +10/-10).
# * the trajectory: Table 1's path (the 1 cm initial offset, the 10 s hold, the quintic
#   straight line of the wrist centre with the waist turned by 90 deg, 1.05 m) and Table 2's
#   printed "total trajectory time 6 s", read as that path out and back, 3 s a leg (assumed:
#   the paper draws no path; the end of the line is a via point at half time, simulate.plan,
#   rest at both ends and zero velocity at the turn by symmetry).  Table 1's velocity /
#   position relation set its move to 3.2 s (reading D); one 6 s move along the path halves
#   the velocity cells (reading plan-D: every position cell 0.85-0.96x, same-sign velocity
#   cells 0.49-0.57x, 2.04x band).  The paper's own velocity / position at +30/+30,
#   (0.65 + 1.8) / (1.25 + 3.6) = 0.51 /s, is mac's 0.57 /s here and 0.31 /s one way.
#   The errors are taken along the 6 s (window).
# * the reading of Fig. 3 (follower: plan): the follower's target is the leader's *plan*, its
#   desired output plus the offset d, with its derivatives; its PD acts on its own tracking
#   error and the optimal coordinator (loop 1, the only loop the paper simulates) on the
#   measured relative error y_b - y_a - d.  The follower's uncancelled gravity error then does
#   not cancel the leader's (which the leader's LQ loop cuts), so opposite-sign columns err
#   (1 + rho) / (1 - rho) the same-sign ones, rho = k1 / (k1 + K1) (1.9 here; the paper 1.83).
# * assumed: the coordinator's weights are the leader's LQ weights (Q = diag(3.2e6, 1.4e4),
#   R = 1, steady state, 001 eq. 30-31 written as eq. 14).
# * the follower (b), not described by the paper (assumed): it faces the leader across the
#   work space, base at [1.0, 0.5, 0] turned by 180 deg about z, holding its wrist centre 0.3 m
#   from the leader's along x (offset d), e.g. the two ends of a 0.3 m object.  Its joints
#   start on that target; along the move it turns its waist from 94 to 6 deg and back (the
#   leader 0 to 90 deg), sigma_min / sigma_max of its dy/dq >= 0.33.
# * a column's errors scale every link mass and inertia of that arm's plant (its hand load
#   too) by (1 + error); the available torque is not lowered (Table 1's reading).
# * the readings not kept (docs/verification.md): plan-A (Table 1's former reading A design,
#   one 6 s move, plant x (1 + p): 1.53x), plan-A-back (the same out and back: 2.25x), plan-D
#   (one 6 s move: 2.04x), measured (the follower on the leader's measured output, the
#   coordinator fitted on the 0/0 column: 4.33x).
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
  poles: {zeta: 1.0, omega_n: 24.9}          # Table 1's reading D
  lq: {q: 3.2e+6, q_rate: 1.4e+4, r: 1.0, horizon: null}   # Table 1's reading D
  coordinator: {q: 3.2e+6, q_rate: 1.4e+4, r: 1.0, horizon: null}   # the leader's LQ weights (assumed)
codegen:
  real: double
simulate:
  q0: [0, 45*deg, 180*deg, 1.642576, 0.712933, 3.289716]
  offset: [0.01, 0, 0]
  move: [0, 0, 0]                            # back to the start ...
  plan:
    via: [[-0.44625315, 0.74635315, 0]]      # ... from Table 1's goal, at half time (3 s a leg)
    via_fractions: [0.5]
  move_time: [10.0, 16.0]                    # Table 2's total trajectory time, 6 s
  duration: 16.0
  window: [10.0, 16.0]
  dt: 0.001
  rate: 166.66666666666666                   # 1 / (6 dt), Table 1's reading D
  table: [[0, 0], [-0.1, -0.1], [0.1, -0.1], [0.2, -0.2], [-0.3, -0.3]]   # plant; the paper's columns x -1
