# A Franka Panda pressing about 10 N on a curved surface while it slides along it: hybrid
# position/force control (001 eq. 17-19) on a sphere of radius 0.3 m centred at (0.5, 0,
# 0.208928), Phi = |p - c| - R (environment[].surface.expression). The output is x, y, f_n,
# yaw, pitch, roll of panda_hand: f_n = k d is the normal force, d = -Phi / |grad Phi| the
# penetration along the sphere's normal at the hand, measured by a wrist sensor at the hand.
# The hand starts 0.5 mm into the sphere 3.7 cm before its top (10 N) and slides 8 cm along x
# and 4 cm along y across the top (z follows the surface) holding 10 N and its orientation.
# A sphere's Phi is a distance, so d and n are exact here.
# Measured (Pinocchio: mac simulate examples/panda_curved.yaml; MuJoCo:
# mac.harness.mujoco_plant.simulate_mujoco on the same controller, docs/laws/hybrid.md
# "Curved surfaces"), 1 kHz controller, 3 s:
#   Pinocchio contact plant (RK4 1 ms): max |force error| 0.0060 N, max position error 5.4 um
#   MuJoCo, the force applied on the hand (RK4 1 ms): 0.017 N, 3.6 um; (0.2 ms): 0.0082 N, 5.0 um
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
