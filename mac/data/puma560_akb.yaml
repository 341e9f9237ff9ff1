# PUMA 560, modified (Craig) Denavit-Hartenberg convention, kinematic and dynamic parameters of
#   B. Armstrong, O. Khatib and J. Burdick, "The explicit dynamic model and inertial
#   parameters of the PUMA 560 arm", Proc. IEEE ICRA 1986, pp. 510-518,
# as published in the Robotics Toolbox for MATLAB, models/mdl_puma560akb.m (P. Corke).
# Rows give alpha_{i-1}, a_{i-1}, theta_i, d_i (modified DH).  SI units.
# r = centre of mass in the link frame; I = [Ixx, Iyy, Izz] about the centre of mass.
# Jm = motor inertia (motor side, kg m^2); G = gear ratio (as in mdl_puma560.m).
# Friction is not given by Armstrong, Khatib & Burdick.  Link 1 has mass 0 by convention.
name: puma560_akb
source: "Armstrong, Khatib & Burdick (1986), Robotics Toolbox mdl_puma560akb.m"
convention: modified
links:
  - {alpha: 0,     a: 0,       d: 0,       m: 0,    r: [0, 0, 0],            I: [0, 0, 0.35],
     Jm: 291e-6, G: -62.6111}
  - {alpha: -pi/2, a: 0,       d: 0.2435,  m: 17.4, r: [0.068, 0.006, -0.016], I: [0.13, 0.524, 0.539],
     Jm: 409e-6, G: 107.815}
  - {alpha: 0,     a: 0.4318,  d: -0.0934, m: 4.8,  r: [0, -0.070, 0.014],   I: [0.066, 0.0125, 0.066],
     Jm: 299e-6, G: -53.7063}
  - {alpha: pi/2,  a: -0.0203, d: 0.4331,  m: 0.82, r: [0, 0, -0.019],       I: [1.8e-3, 1.8e-3, 1.3e-3],
     Jm: 35e-6,  G: 76.0364}
  - {alpha: -pi/2, a: 0,       d: 0,       m: 0.34, r: [0, 0, 0],            I: [0.3e-3, 0.3e-3, 0.4e-3],
     Jm: 35e-6,  G: 71.923}
  - {alpha: pi/2,  a: 0,       d: 0,       m: 0.09, r: [0, 0, 0.032],        I: [0.15e-3, 0.15e-3, 0.04e-3],
     Jm: 35e-6,  G: 76.686}
