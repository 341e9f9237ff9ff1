# One UR5 along a planned move (001, eq. 35-38): the tool turns about one fixed axis (the
# shortest rotation, eq. 38) through two via points, with continuous velocity and acceleration,
# and the move lasts the shortest time within per-output velocity, acceleration and jerk limits.
# codegen.planner also emits the same planner in C (<name>_plan, <name>_ref: docs/c-api.md), for
# firmware handed the via points instead of a whole trajectory.
name: ur5_planned
gravity: [0, 0, -9.81]
arms:
  - name: arm
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    tip: tool0
task:
  orientation: zyx
controller:
  formulation: task_space
  poles: {zeta: 1.0, omega_n: 10.0}
  lq: {q: 100.0, r: 0.01, horizon: null}
codegen:
  planner: 4                                         # at most 4 via points (UR5_PLANNED_PLAN_MAX_VIA)
simulate:
  q0: [0, -1.57, 1.57, -1.57, -1.57, 0]
  move: [0.10, 0.10, -0.05, 0.6, -0.3, 0.4]          # m, m, m, rad (yaw, pitch, roll)
  plan:
    orientation: shortest
    via:                                             # displacements from the start
      - [0.08, 0.0, 0.0, 0.2, 0.0, 0.1]
      - [0.10, 0.06, -0.03, 0.4, -0.2, 0.3]
    limits:
      velocity: [0.2, 0.2, 0.2, 1.0, 1.0, 1.0]       # m/s, rad/s
      acceleration: [1.0, 1.0, 1.0, 4.0, 4.0, 4.0]   # m/s^2, rad/s^2
      jerk: [10, 10, 10, 40, 40, 40]                 # m/s^3, rad/s^3
    start: 0.2
  duration: 3.0
