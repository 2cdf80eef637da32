<!-- Scene 2 of the paper: towels in a laundry basket standing on the floor. -->
<mujoco model="basket scene">
  <include file="basket.xml"/>
  <statistic center="0 0 0.2" extent="1.0"/>
  <visual>
    <headlight diffuse="0.25 0.25 0.25" ambient="0.25 0.25 0.25" specular="0 0 0"/>
    <global azimuth="120" elevation="-35"/>
  </visual>
  <asset>
    <texture type="2d" name="floor" builtin="checker" mark="edge" rgb1="0.55 0.55 0.52"
             rgb2="0.5 0.5 0.47" markrgb="0.6 0.6 0.6" width="300" height="300"/>
    <material name="floor" texture="floor" texuniform="true" texrepeat="5 5" reflectance="0"/>
  </asset>
  <worldbody>
    <light pos="0.8 -0.6 2.5" dir="-0.35 0.25 -1" directional="true" diffuse="0.6 0.6 0.6"/>
    <geom name="floor" type="plane" size="3 3 0.05" material="floor"/>
    <!-- Where things are (read by towelsim.sim.layouts; group 4: not rendered) -->
    <site name="support" pos="0 0 0.010" size="0.005" group="4"/>  <!-- the surface the towels land on (its z) -->
    <site name="roi_lo" pos="-0.26 -0.18 0.013" size="0.005" group="4"/>  <!-- the region of interest handed to the planners: lower corner -->
    <site name="roi_hi" pos="0.26 0.18 0.29" size="0.005" group="4"/>  <!-- ... upper corner -->
    <site name="camera_mount" pos="0 0 0.96" size="0.005" group="4"/>  <!-- the D435's optical centre (looking straight down) -->
    <site name="robot_mount" pos="0.0 -0.55 0.30" size="0.005" group="4"/>  <!-- the robot's base (the bottom of its base, on the pedestal) -->
    <site name="carry_point" pos="0.50 -0.30 0.85" size="0.005" group="4"/>  <!-- where the gripper takes what it holds before GN is read -->
  </worldbody>
</mujoco>
