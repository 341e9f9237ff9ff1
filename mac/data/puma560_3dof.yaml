# PUMA 560 restricted to its first three joints (seed 001's simulations: "PUMA 560 robot
# arms restricted to the motions of the first three joints"), standard Denavit-Hartenberg
# convention, from the table puma560.yaml (Corke & Armstrong-Helouvry 1994, Robotics Toolbox
# mdl_puma560.m): rows 1 and 2 as there; row 3 carries links 3 to 6 as one rigid body, the
# wrist joints 4-6 locked at 0 (frame 4 = frame 3 Tz(0.4318) Rx(pi/2), frames 5 and 6 = frame
# 3 Tz(0.4318) in orientation), folded by the parallel-axis theorem
# (mac.describe.fold_inertia): m = 4.8 + 0.82 + 0.34 + 0.09 = 6.05 kg, r and I (about the
# centre of mass, link-3 axes: [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]) below.  M(q) and g(q) equal
# the first 3 x 3 block of puma560's at q = [q1, q2, q3, 0, 0, 0] (tests/test_paper.py).
# The last link frame is frame 3; the wrist centre is at [0, 0, 0.4318] in it (use a tool).
# SI units: metres, radians, kilograms, kg m^2.  Link 1 has mass 0 by convention.
name: puma560_3dof
source: "Corke & Armstrong-Helouvry (1994), Robotics Toolbox mdl_puma560.m; links 3-6 folded, joints 4-6 locked at 0"
convention: standard
links:
  - {a: 0,      d: 0,       alpha: pi/2,  m: 0,    r: [0, 0, 0],             I: [0, 0.35, 0],
     Jm: 200e-6, G: -62.6111, B: 1.48e-3,  Tc: [0.395, -0.435],     qlim: [-160*deg, 160*deg]}
  - {a: 0.4318, d: 0,       alpha: 0,     m: 17.4, r: [-0.3638, 0.006, 0.2275], I: [0.13, 0.524, 0.539],
     Jm: 200e-6, G: 107.815,  B: 0.817e-3, Tc: [0.126, -0.071],     qlim: [-45*deg, 225*deg]}
  - {a: 0.0203, d: 0.15005, alpha: -pi/2, m: 6.05,
     r: [-0.01610578512, -0.01118677686, 0.1478033058],
     I: [0.2091942589, 0.2295057762, 0.01474585124, -0.0002838644628, -0.007581154116, -0.005265727736],
     Jm: 200e-6, G: -53.7063, B: 1.38e-3,  Tc: [0.132, -0.105],     qlim: [-225*deg, 45*deg]}
