<!--
  Scene for the three-link lizard: includes three_link.xml (the body, SI units) and adds the
  ground, a light and cameras. The ground is visual only: the model's contacts are disabled
  and its ground reaction forces are applied by lizard_mj/three_link/sim.py (Fig 4).
-->
<mujoco model="lizard_three_link_scene">
  <include file="three_link.xml"/>

  <statistic center="0 0 0.03" extent="0.25"/>

  <visual>
    <headlight diffuse="0.3 0.3 0.3" ambient="0.2 0.2 0.2" specular="0 0 0"/>
    <global offwidth="1280" offheight="720"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.62 0.75 0.88" rgb2="0.2 0.25 0.32"
             width="256" height="256"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.76 0.62" rgb2="0.74 0.68 0.55"
             width="300" height="300" mark="edge" markrgb="0.6 0.55 0.45"/>
    <material name="sand" texture="grid" texrepeat="40 40" reflectance="0.05"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 1.5" dir="0 0 -1" directional="true" diffuse="0.5 0.5 0.5"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="sand" contype="0" conaffinity="0"/>
    <camera name="top" mode="trackcom" pos="0 0 0.45" xyaxes="1 0 0 0 1 0"/>
    <camera name="side" mode="trackcom" pos="0 -0.45 0.12" xyaxes="1 0 0 0 0.26 0.97"/>
  </worldbody>
</mujoco>
