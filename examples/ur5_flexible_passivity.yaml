# The flexible UR5 of examples/ur5_flexible.yaml (the UR5 of examples/ur5.yaml:
# example-robot-data's URDF, pose of tool0 as output; seed 004's elastic-joint model
# M(q) qdd + C qd + g(q) = K (theta - q), G^2 Jm theta_dd + K (theta - q) = u) under seed 004's
# own controller, the passivity-based law of its Proposition 1 (docs/laws/flexible_passivity.md).
# gear 101 (the UR5's harmonic drives); rotor inertia chosen as in ur5_voltage.yaml (UR publish
# none): 1.0e-4 kg m^2 for joints 1-3, 3.0e-5 for 4-6 (G^2 Jm = 1.02 and 0.31 kg m^2).
# Joint stiffness K (N m/rad), chosen as in ur5_flexible.yaml: 3e4 for joints 1-3 and 8e3 for
# 4-6, the order of the catalogue torsional stiffness of harmonic drives of those sizes; not
# UR's data (none published).  The gains (controller.passivity) are the law's defaults, chosen
# in docs/laws/flexible_passivity.md ("Gains").
name: ur5_flexible_passivity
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
  formulation: flexible_passivity
