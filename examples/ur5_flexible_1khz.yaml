# The UR5 of ur5_flexible.yaml (elastic joints, seed 004's model: M(q) qdd + C qd + g(q) =
# K (theta - q), G^2 Jm theta_dd + K (theta - q) = u, x = [q, qd, theta, theta_d], relative
# degree 4) with the law designed for the zero-order hold of a 1 kHz tick (controller.sampled,
# over controller.period = 1 ms): the motor equation is linear in theta given q, and the held
# torque takes each motor's rate exactly to the continuous law's value at the tick's end
# (docs/laws/flexible_joint.md, "Sampled data").  The run is ur5_flexible's default one (the
# same start and move, RK4 dt 0.1 ms) ticking at 1 kHz; `mac simulate examples/ur5_flexible.yaml
# --rate 1000` is the same arm with the continuous law under that hold.
name: ur5_flexible_1khz
gravity: [0, 0, -9.81]
arms:
  - name: arm
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    tip: tool0
    motors:
      - {gear: 101, rotor_inertia: 1.0e-4}
      - {gear: 101, rotor_inertia: 1.0e-4}
      - {gear: 101, rotor_inertia: 1.0e-4}
      - {gear: 101, rotor_inertia: 3.0e-5}
      - {gear: 101, rotor_inertia: 3.0e-5}
      - {gear: 101, rotor_inertia: 3.0e-5}
    joint_stiffness: [3.0e4, 3.0e4, 3.0e4, 8.0e3, 8.0e3, 8.0e3]
task:
  orientation: zyx
controller:
  formulation: task_space
  poles: {zeta: 1.0, omega_n: 10.0}
  lq: {q: 100.0, r: 0.01, horizon: null}
  period: 0.001
  sampled: true
simulate:
  q0: [1, -1, 1, -1, 1, -1]
  duration: 2.0
  dt: 1.0e-4
  rate: 1000
  move: [0.05, 0, 0, 0.1, 0, 0]
  move_time: [0.0, 1.0]
