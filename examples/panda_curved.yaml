# A Franka Panda pressing about 10 N on a curved surface while it slides along it: hybrid
# position/force control (001 eq. 17-19) on a sphere of radius 0.3 m centred at (0.5, 0,
# 0.208928), Phi = |p - c| - R (environment[].surface.expression). The output is x, y, f_n,
# yaw, pitch, roll of panda_hand: f_n = k d is the normal force, d = -Phi / |grad Phi| the
# penetration along the sphere's normal at the hand, measured by a wrist sensor at the hand.
# The hand starts 0.5 mm into the sphere 3.7 cm before its top, and slides 8 cm along x and
# 4 cm along y across the top (z follows the surface: 2.3 mm up, then down) holding 10 N and
# its orientation. A sphere's Phi is a distance, so d and n are exact here.
# Measured (python -m mac simulate examples/panda_curved.yaml; the MuJoCo run with
# mac.harness.mujoco_plant.simulate_mujoco, see docs/laws/hybrid.md "Curved surfaces"):
#   Pinocchio plant: max |force error| 4.4e-05 N, max |position error| 1.1e-08 m
#   MuJoCo plant (dt 0.2 ms, the force applied on the hand): 4.6e-05 N, 1.1e-08 m
name: panda_curved
gravity: [0, 0, -9.81]
arms:
  - name: arm
    urdf: package://example-robot-data/robots/panda_description/urdf/panda.urdf
    tip: panda_hand
task:
  orientation: zyx
  force: [z]
environment:
  - arm: arm
    surface: {expression: "sqrt((x - 0.5)**2 + y**2 + (z - 0.208928)**2) - 0.3"}
    stiffness: 20000      # N/m
    damping: 30           # N s/m
sensors:
  - arm: arm
    frame: panda_hand
controller:
  formulation: task_space
  poles: {zeta: 1.0, omega_n: 10.0}
  lq: {q: 100.0, r: 0.01, horizon: null}
  null_damping: 10.0
simulate:
  q0: [0, -0.3, 0, -2.2, 0, 1.9, 0.785]
  duration: 3.0
  move: [0.08, 0.04, 0, 0, 0, 0]   # 8 cm along x, 4 cm along y, the normal force held at 10 N
  move_time: [0.5, 2.5]
