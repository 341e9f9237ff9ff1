# PUMA 560, standard Denavit-Hartenberg convention, with the dynamics of
#   P. I. Corke and B. Armstrong-Helouvry, "A search for consensus among model parameters
#   reported for the PUMA 560 robot", Proc. IEEE ICRA 1994, pp. 1608-1613,
# as published in the Robotics Toolbox for MATLAB, models/mdl_puma560.m (P. Corke).
# SI units: metres, radians, kilograms, kg m^2.  r = centre of mass in the link frame,
# I = [Ixx, Iyy, Izz] about the centre of mass (products of inertia 0).
# Jm (motor inertia, kg m^2), G (gear ratio), B (viscous friction, N m s/rad) and
# Tc (Coulomb friction [positive, negative direction], N m) are referred to the motor side.
# Link 1 has mass 0 by convention: it was not measured and does not affect tau_1
# (Corke & Armstrong-Helouvry 1994); its inertia is about the joint-1 axis.
# Base at the shoulder (d1 = 0, as in mdl_puma560.m; the Python toolbox adds the pedestal).
name: puma560
source: "Corke & Armstrong-Helouvry (1994), Robotics Toolbox mdl_puma560.m"
convention: standard
links:
  - {a: 0,      d: 0,       alpha: pi/2,  m: 0,    r: [0, 0, 0],             I: [0, 0.35, 0],
     Jm: 200e-6, G: -62.6111, B: 1.48e-3,  Tc: [0.395, -0.435],     qlim: [-160*deg, 160*deg]}
  - {a: 0.4318, d: 0,       alpha: 0,     m: 17.4, r: [-0.3638, 0.006, 0.2275], I: [0.13, 0.524, 0.539],
     Jm: 200e-6, G: 107.815,  B: 0.817e-3, Tc: [0.126, -0.071],     qlim: [-45*deg, 225*deg]}
  - {a: 0.0203, d: 0.15005, alpha: -pi/2, m: 4.8,  r: [-0.0203, -0.0141, 0.070], I: [0.066, 0.086, 0.0125],
     Jm: 200e-6, G: -53.7063, B: 1.38e-3,  Tc: [0.132, -0.105],     qlim: [-225*deg, 45*deg]}
  - {a: 0,      d: 0.4318,  alpha: pi/2,  m: 0.82, r: [0, 0.019, 0],         I: [1.8e-3, 1.3e-3, 1.8e-3],
     Jm: 33e-6,  G: 76.0364,  B: 71.2e-6,  Tc: [11.2e-3, -16.9e-3], qlim: [-110*deg, 170*deg]}
  - {a: 0,      d: 0,       alpha: -pi/2, m: 0.34, r: [0, 0, 0],             I: [0.3e-3, 0.4e-3, 0.3e-3],
     Jm: 33e-6,  G: 71.923,   B: 82.6e-6,  Tc: [9.26e-3, -14.5e-3], qlim: [-100*deg, 100*deg]}
  - {a: 0,      d: 0,       alpha: 0,     m: 0.09, r: [0, 0, 0.032],         I: [0.15e-3, 0.15e-3, 0.04e-3],
     Jm: 33e-6,  G: 76.686,   B: 36.7e-6,  Tc: [3.96e-3, -10.5e-3], qlim: [-266*deg, 266*deg]}
