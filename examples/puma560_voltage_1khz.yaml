# The PUMA 560 of puma560_voltage.yaml (armature voltages in, x = [q, qd, i], relative degree 3;
# seed 001 eq. 2 and 20-23) with the law designed for the zero-order hold of a 1 kHz tick
# (controller.sampled, over controller.period = 1 ms): the motors' electrical dynamics,
# L di/dt = u - R i - ke G qd, are linear per joint, and the held voltage takes each current
# exactly to the continuous law's value at the tick's end (docs/laws/motor_voltage.md,
# "Sampled data").  The run is the default one of puma560_voltage (the same start and move,
# RK4 dt 0.1 ms) ticking at 1 kHz; `mac simulate examples/puma560_voltage.yaml --rate 1000` is
# the same arm with the continuous law under that hold.
name: puma560_voltage_1khz
gravity: [0, 0, -9.81]
arms:
  - name: arm
    dh: puma560
    motors: puma560
task:
  orientation: zyx
controller:
  formulation: task_space
  input: voltage
  poles: {zeta: 1.0, omega_n: 10.0}
  lq: {q: 100.0, r: 0.01, horizon: null}
  period: 0.001
  sampled: true
simulate:
  q0: [0.5, 1.07, -1.07, 0.0236, 0.5, -0.5]
  duration: 2.0
  dt: 1.0e-4
  rate: 1000
  move: [0.05, 0, 0, 0.1, 0, 0]
  move_time: [0.0, 1.0]
