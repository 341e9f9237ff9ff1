# One UR5 read from a MuJoCo MJCF file (examples/mjcf/ur5-style.xml, Menagerie style), the
# pose of its tool0 site as the output.  The same arm as examples/ur5.yaml (the file was made
# from that URDF), here the user's MuJoCo model: mac verify checks mac's model against
# Pinocchio's parse of the file, tests/test_mjcf.py against MuJoCo's own inverse dynamics, and
# `mac simulate --plant mujoco` runs the loop on MuJoCo loading this very file.
#
# Measured (2-core machine shared with other builds, load average 17-38; one run each):
#   mac verify examples/ur5_mjcf.yaml: ok, every quantity within 2.6e-13 relative of Pinocchio
#     (output_drift; the rest 2e-14), 16.8 s wall (describe 552 ms on its first read: MuJoCo's
#     import and compile)
#   mac simulate examples/ur5_mjcf.yaml --plant mujoco: status 0 on all 3001 ticks, max position
#     error 0.0073 mm, max ZYX angle error 0.00128 mrad, max |tau| 27.8 N m, 22.6 s wall; the
#     Pinocchio plant's run (without --plant) prints the same numbers, its states within 9e-16
#     of MuJoCo's (tests/test_mjcf.py)
#   mac bench examples/ur5_mjcf.yaml (another day, load average about 6: a test run and two
#     builds beside it): 2.874 us/tick, 5,299 instructions/tick (callgrind), the Pinocchio
#     reference of the same file 19.588 us/tick, ratio 6.82x (rounds 6.74-7.08x); examples/ur5.yaml
#     (the URDF) 5,307 instructions at that commit
name: ur5_mjcf
gravity: [0, 0, -9.81]
arms:
  - name: arm
    mjcf: mjcf/ur5-style.xml
    tip: tool0
task:
  orientation: zyx
controller:
  formulation: task_space
  poles: {zeta: 1.0, omega_n: 10.0}
  lq: {q: 100.0, r: 0.01, horizon: null}
simulate:
  q0: [0, -1.5707963267948966, 1.5707963267948966, -1.5707963267948966, -1.5707963267948966, 0]   # the file's "home" key
  duration: 3.0
  move: [0.1, 0.05, -0.05, 0.2, 0, 0]   # 10 cm, 5 cm, -5 cm and 0.2 rad of yaw of tool0, 0.5-2.5 s
  move_time: [0.5, 2.5]
  dt: 0.001
  rate: 1000
