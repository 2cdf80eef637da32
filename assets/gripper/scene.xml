<!-- towelsim's parallel gripper alone, hanging above a floor, for viewing and testing
     (python -m mujoco.viewer --mjcf=assets/gripper/scene.xml). -->
<mujoco model="gripper scene">
  <include file="gripper.xml"/>
  <option timestep="0.002" integrator="implicitfast"/>
  <statistic center="0 0 0.3" extent="0.4"/>
  <visual>
    <headlight diffuse="0.4 0.4 0.4" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="120" elevation="-25"/>
  </visual>
  <asset>
    <texture type="2d" name="floor" builtin="checker" mark="edge" rgb1="0.55 0.55 0.52"
             rgb2="0.5 0.5 0.47" markrgb="0.6 0.6 0.6" width="300" height="300"/>
    <material name="floor" texture="floor" texuniform="true" texrepeat="5 5" reflectance="0"/>
  </asset>
  <worldbody>
    <light pos="0.8 -0.6 2.5" dir="-0.35 0.25 -1" directional="true" diffuse="0.6 0.6 0.6"/>
    <geom name="floor" type="plane" size="3 3 0.05" material="floor"/>
  </worldbody>
</mujoco>
