<!--
  A UR5 in the style of the MuJoCo Menagerie (one file, default classes, an explicit <inertial>
  per body, joint ranges, the tool flange as a site).  Made once from example-robot-data's
  robots/ur_description/urdf/ur5_robot.urdf (BSD-3-Clause, Universal Robots' published masses,
  centres of mass and inertias): MuJoCo's URDF compiler (mujoco.MjModel.from_xml_path on the
  URDF, meshes removed, then mujoco.mj_saveLastXML) gave the tree, tidied by hand with the
  URDF's numbers at full precision.  The link shapes are capsules for viewing only (no mass,
  no collision: the inertias are the <inertial> elements').  mac reads it as
  examples/ur5_mjcf.yaml does (arms[].mjcf); docs/system-file.md#mjcf-arms.
-->
<mujoco model="ur5-style">
  <compiler angle="radian" autolimits="true"/>

  <option integrator="implicitfast"/>

  <default>
    <default class="ur5">
      <!-- the UR5's joints are frictionless in its URDF; mac's model has no joint friction -->
      <joint axis="0 1 0" range="-6.283185307179586 6.283185307179586" armature="0" damping="0"/>
      <default class="size3">
        <joint actuatorfrcrange="-150 150"/>
      </default>
      <default class="size1">
        <joint actuatorfrcrange="-28 28"/>
      </default>
      <default class="visual">
        <geom type="capsule" contype="0" conaffinity="0" group="2" mass="0" rgba="0.7 0.7 0.7 1"/>
      </default>
      <site size="0.005" group="4"/>
    </default>
  </default>

  <worldbody>
    <light name="top" pos="0 0 2" directional="true"/>
    <body name="base_link" childclass="ur5">
      <inertial pos="0 0 0" mass="4.0" diaginertia="0.00443333156 0.00443333156 0.0072"/>
      <geom class="visual" size="0.06" fromto="0 0 0 0 0 0.089159"/>
      <body name="shoulder_link" pos="0 0 0.089159">
        <inertial pos="0 0 0" mass="3.7" diaginertia="0.010267495893 0.010267495893 0.00666"/>
        <joint name="shoulder_pan_joint" class="size3" axis="0 0 1"/>
        <geom class="visual" size="0.06" fromto="0 0 0 0 0.13585 0"/>
        <body name="upper_arm_link" pos="0 0.13585 0" quat="0.7071067811865476 0 0.7071067811865476 0">
          <inertial pos="0 0 0.28" mass="8.393" diaginertia="0.22689067591 0.22689067591 0.0151074"/>
          <joint name="shoulder_lift_joint" class="size3"/>
          <geom class="visual" size="0.05" fromto="0 0 0 0 0 0.425"/>
          <body name="forearm_link" pos="0 -0.1197 0.425">
            <inertial pos="0 0 0.25" mass="2.275" diaginertia="0.049443313556 0.049443313556 0.004095"/>
            <joint name="elbow_joint" class="size3" range="-3.141592653589793 3.141592653589793"/>
            <geom class="visual" size="0.04" fromto="0 0 0 0 0 0.39225"/>
            <body name="wrist_1_link" pos="0 0 0.39225" quat="0.7071067811865476 0 0.7071067811865476 0">
              <inertial pos="0 0 0" mass="1.219" diaginertia="0.111172755531 0.111172755531 0.21942"/>
              <joint name="wrist_1_joint" class="size1"/>
              <geom class="visual" size="0.04" fromto="0 0 0 0 0.093 0"/>
              <body name="wrist_2_link" pos="0 0.093 0">
                <inertial pos="0 0 0" mass="1.219" diaginertia="0.111172755531 0.111172755531 0.21942"/>
                <joint name="wrist_2_joint" class="size1" axis="0 0 1"/>
                <geom class="visual" size="0.04" fromto="0 0 0 0 0 0.09465"/>
                <body name="wrist_3_link" pos="0 0 0.09465">
                  <inertial pos="0 0 0" mass="0.1879" diaginertia="0.0171364731454 0.0171364731454 0.033822"/>
                  <joint name="wrist_3_joint" class="size1"/>
                  <geom class="visual" size="0.035" fromto="0 0 0 0 0.0823 0"/>
                  <!-- the URDF's tool0: the flange, z out of the wrist -->
                  <site name="tool0" pos="0 0.0823 0" quat="0.7071067811865476 -0.7071067811865476 0 0"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- Menagerie's arms carry actuators; mac drives the joints itself (the MuJoCo plant applies
       the controller's torques as generalized forces and leaves these out) -->
  <actuator>
    <motor class="size3" name="shoulder_pan" joint="shoulder_pan_joint" ctrlrange="-150 150"/>
    <motor class="size3" name="shoulder_lift" joint="shoulder_lift_joint" ctrlrange="-150 150"/>
    <motor class="size3" name="elbow" joint="elbow_joint" ctrlrange="-150 150"/>
    <motor class="size1" name="wrist_1" joint="wrist_1_joint" ctrlrange="-28 28"/>
    <motor class="size1" name="wrist_2" joint="wrist_2_joint" ctrlrange="-28 28"/>
    <motor class="size1" name="wrist_3" joint="wrist_3_joint" ctrlrange="-28 28"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 -1.5707963267948966 1.5707963267948966 -1.5707963267948966 -1.5707963267948966 0"/>
  </keyframe>
</mujoco>
