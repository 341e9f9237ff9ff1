# Seed 002's second simulation (section 4): the same case as two_planar3_circle.yaml with the
# world coordinates r_p = [x, theta] of the object instead of the curvilinear ones, "so the
# controller is implemented in the world space" (J_c = [[cos phi, sin phi, 0], [1, 0, 0],
# [0, 0, 1]]).  The object moves along the ring to the same end point, x from 0 to
# cos(pi/2 - 0.5) = 0.479 m, and turns 0.2 rad; the force and the gains as there.
name: two_planar_circle_world
gravity: [0, -9.81, 0]
arms:
  - name: arm1
    dh: planar3
    base: {xyz: [-1.25, 0, 0]}
  - name: arm2
    dh: planar3
    base: {xyz: [1.25, 0, 0], rpy: [0, 0, 3.141592653589793]}
object:
  mass: 20.0                            # the controller's estimate (true: 40 kg)
  com: [0, 0, 0]
  inertia: [1.0, 1.0, 2.0, 0, 0, 0]     # Izz = I0's estimate (true: 4 kg m^2)
  grasps:
    arm1: {xyz: [-0.25, 0, 0]}
    arm2: {xyz: [0.25, 0, 0], rpy: [0, 0, 3.141592653589793]}
  constraint:
    surface: sqrt(x**2 + y**2) - 1
    point: [0, 0, 0]
    coordinates: ["x", "yaw"]
task:
  orientation: planar
controller:
  formulation: variable_structure
  sliding:
    lambda: [20, 20, 0.01]
    R: [1000, 1000, 3000]
    epsilon: [1, 1, 1]
    boundary: [0.005, 0.005, 0.005]
simulate:
  object_pose: [0, 1, 0]
  q0: [1.2, -1.0, -0.2, -1.2, 1.0, 0.2]
  duration: 3.0
  window: [0.1, 3.0]                    # the errors after the start (from rest, the object 40 kg)
  offset: [0, 0, 20]                    # the force reference starts at 20 N
  move: [0.479425538604203, 0.2, 10]     # x: cos(pi/2 - 0.5), the same end point on the ring
  move_time: [0.5, 2.5]
  plant:
    object: {mass: 40.0, inertia: [1.0, 1.0, 4.0, 0, 0, 0]}
