# The 3-link planar arm of the simulation case (section 4, eq. 38 and the parameter list) of
#   "Robust constrained motion control of multi-arm robots holding a common object"
#   (paper 002 of docs/sources.md): m = 10, 10, 5 kg; I = 1, 1, 0.2 kg m^2 (about the centres of
#   mass, normal to the plane); link lengths L = 1.25, 1.25, 0.2 m; centres of mass at
#   l = 0.65, 0.65, 0.1 m from each link's proximal joint.  The paper writes the model in
#   absolute link angles; here the joints are relative (standard DH, all axes parallel to z),
#   so the arm moves in the x-y plane and gravity belongs along -y in the system file.
# Standard DH puts link i's frame at its distal end, so the centre of mass is at x = l - L.
# The paper gives only the in-plane inertia Izz; Ixx = I/100 and Iyy = I (a slender link
# along x) are placeholders that planar motion never excites.
name: planar3
source: "seed 002, section 4 (two planar 3-DOF arms holding a common object)"
convention: standard
links:
  - {a: 1.25, d: 0, alpha: 0, m: 10, r: [-0.60, 0, 0], I: [0.01, 1.0, 1.0]}
  - {a: 1.25, d: 0, alpha: 0, m: 10, r: [-0.60, 0, 0], I: [0.01, 1.0, 1.0]}
  - {a: 0.2,  d: 0, alpha: 0, m: 5,  r: [-0.10, 0, 0], I: [0.002, 0.2, 0.2]}
