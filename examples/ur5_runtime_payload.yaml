# One UR5 (example-robot-data) whose payload and poles are runtime parameters: compiled with
# the 2 kg it holds in the file, set to another load at run time (<name>_set_params,
# ctrl.params) without recompiling; the model (M, C qd + G) follows it on the next tick (001's
# "updated algebraically when the load changes"), and a retuned zeta, omega_n the pole gains
# (the LQ loop off: its tables would be designed from the poles at compile time).
# benchmarks/runtime_params.py runs it carrying 4 kg.
name: ur5_rp
gravity: [0, 0, -9.81]
arms:
  - name: arm
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    tip: tool0
    payload: {mass: 2.0, com: [0, 0, 0.05], inertia: [0.004, 0.004, 0.003]}
task:
  orientation: zyx
controller:
  formulation: task_space
  poles: {zeta: 1.0, omega_n: 10.0}
  lq: null
codegen:
  runtime_parameters: [arms.arm.payload, controller.poles]
