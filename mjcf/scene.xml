<!--
  Scene for the biomechanical lizard: includes lizard.xml (the body, SI units) and adds the
  ground, lights and cameras. The ground is visual only: the model's contacts are disabled and
  each stance hind toe is pinned to the ground by a connect equality (lizard.xml). The
  simulator (lizard_mj/biomech/sim.py) sets the body plane at the gait's hip height, so the
  ground is the plane z = 0 (section 3B).
-->
<mujoco model="lizard_scene">
  <include file="lizard.xml"/>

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
    <light name="fill" pos="0.3 -0.3 0.4" dir="-0.5 0.5 -0.7" diffuse="0.3 0.3 0.3"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="sand" contype="0" conaffinity="0"/>
    <camera name="top" mode="trackcom" pos="0 0 0.4" xyaxes="1 0 0 0 1 0"/>
    <camera name="side" mode="trackcom" pos="0 -0.3 0.07" xyaxes="1 0 0 0 0.25 1"/>
    <camera name="tracking" mode="trackcom" pos="-0.22 -0.22 0.16" xyaxes="0.707 -0.707 0 0.3 0.3 0.9"/>
  </worldbody>
</mujoco>
