<!-- Universal Robots UR5e, built for towelsim from primitives. Kinematics: UR's published
     standard DH parameters of the UR5e (d1 = 0.1625, a2 = -0.425, a3 = -0.3922, d4 = 0.1333, d5 = 0.0997, d6 = 0.0996 m,
     alpha = pi/2, 0, 0, pi/2, -pi/2, 0). Each link body sits at DH frame i-1 and turns about
     its own z axis; the next body is at Tz(d_i) Tx(a_i) Rx(alpha_i), so the forward kinematics
     is the DH chain exactly. Masses and centres of mass from UR's published dynamic
     parameters (sum 21.1 kg against the 20.6 kg of the datasheet); inertias are those of
     solid cylinders of the link's size (approximate). Joint limits +-2 pi (elbow +-pi); torque
     limits 150 N m (size-3 joints) and 28 N m (size-1 wrist joints), from the datasheet.


     The tool flange is the site "flange"; the gripper (assets/gripper) is attached there in
     code (towelsim.robot.arm.robot_spec).

     Collision: capsules and boxes in class "collision" (contype 2, conaffinity 1), so the
     robot collides with the scene and the towels but never with itself. -->
<mujoco model="ur5e">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="ur5e">
      <joint axis="0 0 1" armature="0.1" damping="0" range="-6.28319 6.28319"
             actuatorgravcomp="true"/>
      <position ctrlrange="-6.28319 6.28319"/>
      <default class="visual">
        <geom type="cylinder" contype="0" conaffinity="0" group="2" density="0"
              rgba="0.72 0.74 0.76 1"/>
        <default class="joint_cap">
          <geom rgba="0.18 0.42 0.70 1"/>
        </default>
      </default>
      <default class="collision">
        <geom type="capsule" contype="2" conaffinity="1" group="3" density="0" condim="3"
              friction="0.5 0.005 0.0001" rgba="0.5 0.5 0.5 0.4"/>
      </default>
      <default class="size3">
        <joint actuatorfrcrange="-150 150"/>
        <position kp="2000" kv="400" forcerange="-150 150"/>
        <default class="size3_limited">
          <joint range="-3.14159 3.14159"/>
          <position ctrlrange="-3.14159 3.14159"/>
        </default>
      </default>
      <default class="size1">
        <joint actuatorfrcrange="-28 28"/>
        <position kp="500" kv="100" forcerange="-28 28"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" childclass="ur5e">
      <inertial mass="4.0" pos="0 0 0.045" diaginertia="0.0083 0.0083 0.0113"/>
      <geom class="visual" size="0.075 0.045" pos="0 0 0.045" rgba="0.25 0.25 0.27 1"/>
      <geom class="collision" type="cylinder" size="0.075 0.045" pos="0 0 0.045"/>

      <body name="shoulder_link" gravcomp="1">
        <inertial mass="3.761" pos="0 -0.00193 0.13689" diaginertia="0.0079 0.0079 0.0068"/>
        <joint name="shoulder_pan" class="size3"/>
        <geom class="joint_cap" size="0.06 0.06" pos="0 0 0.125"/>
        <geom class="joint_cap" size="0.06 0.07" pos="0 -0.07 0.1625" quat="0.7071068 0.7071068 0 0"/>
        <geom class="collision" size="0.062" fromto="0 0 0.09 0 0 0.1625"/>
        <geom class="collision" size="0.062" fromto="0 0.0 0.1625 0 -0.13 0.1625"/>

        <body name="upper_arm_link" gravcomp="1" pos="0 0 0.1625" quat="0.7071068 0.7071068 0 0">
          <inertial mass="8.058" pos="-0.2125 0 0.11336" diaginertia="0.0101 0.1263 0.1263"/>
          <joint name="shoulder_lift" class="size3"/>
          <geom class="visual" size="0.045" fromto="-0.04 0 0.138 -0.385 0 0.138"/>
          <geom class="joint_cap" size="0.05 0.06" pos="-0.425 0 0.085"/>
          <geom class="collision" size="0.05" fromto="0 0 0.138 -0.425 0 0.138"/>
          <geom class="collision" size="0.05" fromto="-0.425 0 0.138 -0.425 0 0.03"/>

          <body name="forearm_link" gravcomp="1" pos="-0.425 0 0">
            <inertial mass="2.846" pos="-0.2422 0 0.0265" diaginertia="0.0023 0.0376 0.0376"/>
            <joint name="elbow" class="size3_limited"/>
            <geom class="visual" size="0.038" fromto="-0.04 0 0.007 -0.36 0 0.007"/>
            <geom class="joint_cap" size="0.04 0.05" pos="-0.3922 0 0.06"/>
            <geom class="collision" size="0.04" fromto="0 0 0.007 -0.3922 0 0.007"/>
            <geom class="collision" size="0.04" fromto="-0.3922 0 0.007 -0.3922 0 0.09"/>

            <body name="wrist_1_link" gravcomp="1" pos="-0.3922 0 0">
              <inertial mass="1.37" pos="0 -0.01634 0.1315" diaginertia="0.0017 0.0017 0.0011"/>
              <joint name="wrist_1" class="size1"/>
              <geom class="joint_cap" size="0.04 0.045" pos="0 0 0.1333"/>
              <geom class="collision" size="0.04" fromto="0 0 0.09 0 0 0.17"/>

              <body name="wrist_2_link" gravcomp="1" pos="0 0 0.1333" quat="0.7071068 0.7071068 0 0">
                <inertial mass="1.3" pos="0 0.01634 0.0979" diaginertia="0.0016 0.0016 0.0011"/>
                <joint name="wrist_2" class="size1"/>
                <geom class="joint_cap" size="0.04 0.045" pos="0 0 0.0997"
                      quat="0.7071068 -0.7071068 0 0"/>
                <geom class="collision" size="0.04" fromto="0 0 0.04 0 0 0.0997"/>

                <body name="wrist_3_link" gravcomp="1" pos="0 0 0.0997" quat="0.7071068 -0.7071068 0 0">
                  <inertial mass="0.365" pos="0 0 0.0984" diaginertia="0.0002 0.0002 0.0003"/>
                  <joint name="wrist_3" class="size1"/>
                  <geom class="visual" size="0.0375 0.01" pos="0 0 0.0896"/>
                  <geom class="collision" size="0.04" fromto="0 0 -0.04 0 0 0.0746"/>
                  <site name="flange" pos="0 0 0.0996" size="0.005" group="4"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="shoulder_pan" joint="shoulder_pan" class="size3"/>
    <position name="shoulder_lift" joint="shoulder_lift" class="size3"/>
    <position name="elbow" joint="elbow" class="size3_limited"/>
    <position name="wrist_1" joint="wrist_1" class="size1"/>
    <position name="wrist_2" joint="wrist_2" class="size1"/>
    <position name="wrist_3" joint="wrist_3" class="size1"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="-1.5052 -2.1462 2.0631 -1.4878 -1.5708 -1.5052"
         ctrl="-1.5052 -2.1462 2.0631 -1.4878 -1.5708 -1.5052"/>
  </keyframe>
</mujoco>
