<!-- towelsim's two-finger parallel gripper, built from primitives (not a vendor model),
     sized like a Robotiq 2F-85. A coupling and palm on the tool flange (this model's
     origin), two fingers on slide joints kept symmetric by an equality, driven through the
     tendon left + right (= the opening between the pads) by one position actuator whose
     force is limited to +-20 N, i.e. the pinch force of each finger. Stroke 0 to 85 mm; the
     finger target follows ctrl through a 0.1 s first-order filter (timeconst), so the
     fingers close at about 0.1 m/s each and the pinch force rises smoothly to the limit
     instead of overshooting it on impact (a Robotiq 2F-85 closes at up to 0.15 m/s). ctrl
     may go 5 mm below closed: commanded there the servo presses with its force limit once
     the fingers are blocked (towelsim.robot.arm.RobotHandle.grip). Pads 40 mm long, 20 mm
     wide, 8 mm thick (square tips), friction 1.0, priority 1; the fingers stop 1 mm short
     of the pads meeting. The TCP site sits midway between the pad tips with z = approach
     (out of the gripper) and x = the closing axis.

     Attached to an arm's flange in code (towelsim.robot.arm.robot_spec: MjSpec attach at
     the arm's "attachment_site"); gripper_scene.xml shows it alone.

     Collision: boxes in class "gripper_collision" (contype 2, conaffinity 1), so the
     gripper collides with the scene and the towels but never with the arm. -->
<mujoco model="gripper">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="gripper">
      <joint axis="0 0 1" armature="0.1" damping="0" actuatorgravcomp="true"/>
      <default class="gripper_visual">
        <geom type="cylinder" contype="0" conaffinity="0" group="2" density="0"
              rgba="0.72 0.74 0.76 1"/>
      </default>
      <default class="gripper_collision">
        <geom type="capsule" contype="2" conaffinity="1" group="3" density="0" condim="3"
              friction="0.5 0.005 0.0001" rgba="0.5 0.5 0.5 0.4"/>
        <default class="pad">
          <geom type="box" friction="1.0 0.005 0.0001" condim="3" rgba="0.15 0.15 0.15 1"
                priority="1" solref="0.01 1" solimp="0.95 0.99 0.001"
                group="2"/>
        </default>
      </default>
      <default class="finger">
        <joint type="slide" range="0.0005 0.0425" armature="0.05" damping="10"/>
      </default>
    </default>
  </default>

  <worldbody>
      <body name="gripper" childclass="gripper" gravcomp="1">
        <inertial mass="0.7" pos="0 0 0.045" diaginertia="0.0012 0.0008 0.0009"/>
        <geom class="gripper_visual" size="0.0375 0.006" pos="0 0 0.006"
              rgba="0.25 0.25 0.27 1"/>
        <geom name="palm" class="gripper_visual" type="box" size="0.065 0.025 0.035"
              pos="0 0 0.047" rgba="0.30 0.30 0.32 1"/>
        <geom class="gripper_collision" type="cylinder" size="0.0375 0.006" pos="0 0 0.006"/>
        <geom class="gripper_collision" type="box" size="0.065 0.025 0.035" pos="0 0 0.047"/>
        <site name="tcp" pos="0 0 0.152" size="0.004" rgba="1 0.2 0.2 1" group="4"/>

        <body name="left_finger" gravcomp="1" pos="0 0 0.082">
          <inertial mass="0.05" pos="0.005 0 0.03" diaginertia="2e-5 2e-5 5e-6"/>
          <joint name="left_finger" class="finger" axis="1 0 0"/>
          <geom class="gripper_visual" type="box" size="0.005 0.01 0.015" pos="0.007 0 0.015"/>
          <geom class="gripper_collision" type="box" size="0.005 0.01 0.015"
                pos="0.007 0 0.015"/>
          <geom name="left_pad" class="pad" size="0.004 0.01 0.02"
                pos="0.004 0 0.05"/>
        </body>
        <body name="right_finger" gravcomp="1" pos="0 0 0.082">
          <inertial mass="0.05" pos="-0.005 0 0.03" diaginertia="2e-5 2e-5 5e-6"/>
          <joint name="right_finger" class="finger" axis="-1 0 0"/>
          <geom class="gripper_visual" type="box" size="0.005 0.01 0.015"
                pos="-0.007 0 0.015"/>
          <geom class="gripper_collision" type="box" size="0.005 0.01 0.015"
                pos="-0.007 0 0.015"/>
          <geom name="right_pad" class="pad" size="0.004 0.01 0.02"
                pos="-0.004 0 0.05"/>
        </body>
      </body>
  </worldbody>

  <contact>
    <exclude body1="left_finger" body2="right_finger"/>
  </contact>

  <tendon>
    <fixed name="opening">
      <joint joint="left_finger" coef="1"/>
      <joint joint="right_finger" coef="1"/>
    </fixed>
  </tendon>

  <equality>
    <joint name="finger_coupling" joint1="right_finger" joint2="left_finger" polycoef="0 1 0 0 0"
           solref="0.005 1"/>
  </equality>

  <actuator>
    <position name="gripper" tendon="opening" kp="5000" dampratio="1" timeconst="0.1"
              ctrlrange="-0.005 0.085" forcerange="-20 20"/>
  </actuator>
</mujoco>
