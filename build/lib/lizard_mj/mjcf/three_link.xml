<!--
  Three-link horizontal-plane lizard (Kim, Kim, Park & Seo, PLOS ONE 2020, section 2, appendix A1).

  Anterior body, posterior body (pelvis) and tail of Callisaurus draconoides as homogeneous
  cylinders, joined by a waist and a tail hinge about the vertical. The root is planar: two
  slides (x, y) and a yaw hinge located at the posterior body's centre of mass.

  Units: SI throughout (m, kg, s, rad, N, N*m). Default morphometrics are Fig 5(a):
  l = 66 / 42 / 84 mm, m = 4.0 / 4.0 / 2.0 g, widths 16.5 / 13 / 4.5 mm (Table 2).
  Variants (Fig 5 b-e) are made from this file by lizard_mj.three_link.model.make_spec, which
  edits it with mujoco.MjSpec; do not copy this file to change a number.
  Derivation of every number, including the actuator gains: mjcf/README.md.
  This file holds the body only; three_link_scene.xml adds the ground, lights and cameras.
-->
<mujoco model="lizard_three_link">
  <compiler angle="radian" autolimits="true" inertiafromgeom="true"/>

  <!-- RK4, as the paper integrated its model; 3680 steps per pelvis period Tp = 0.092 s. -->
  <option timestep="2.5e-5" integrator="RK4" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>

  <asset>
    <material name="skin" rgba="0.55 0.62 0.40 1"/>
    <material name="pelvis" rgba="0.45 0.52 0.33 1"/>
    <material name="tail" rgba="0.62 0.66 0.45 1"/>
  </asset>

  <default>
    <default class="three_link">
      <!-- Links: one geom each, homogeneous cylinder, mass set, inertia computed from shape. -->
      <geom type="cylinder" contype="0" conaffinity="0" group="1"/>
      <joint type="hinge" axis="0 0 1" damping="0" armature="0"/>
      <default class="root_slide">
        <joint type="slide"/>
      </default>
      <!-- Waist and tail PD servos, Eq (1): see mjcf/README.md for the gains. -->
      <default class="waist_servo">
        <position kp="0.372" kv="0.00248"/>
      </default>
      <default class="tail_servo">
        <position kp="0.360" kv="0.00240"/>
      </default>
      <!-- Ground-reaction-moment (GRM, M_z) servo on the root yaw: holds q2 = 20 deg sin(2 pi t/Tp). -->
      <default class="grm_servo">
        <position kp="1.99" kv="0.0133"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="posterior" pos="0 0 0.03" childclass="three_link">
      <joint name="root_x" class="root_slide" axis="1 0 0"/>
      <joint name="root_y" class="root_slide" axis="0 1 0"/>
      <joint name="root_yaw"/>
      <geom name="posterior" fromto="-0.021 0 0 0.021 0 0" size="0.0065" mass="0.004"
            material="pelvis"/>
      <site name="waist_site" pos="0.021 0 0" size="0.002" group="3"/>
      <site name="tail_site" pos="-0.021 0 0" size="0.002" group="3"/>

      <body name="anterior" pos="0.021 0 0">
        <joint name="waist"/>
        <geom name="anterior" fromto="0 0 0 0.066 0 0" size="0.00825" mass="0.004" material="skin"/>
      </body>

      <body name="tail" pos="-0.021 0 0">
        <joint name="tail"/>
        <geom name="tail" fromto="0 0 0 -0.084 0 0" size="0.00225" mass="0.002" material="tail"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="waist" joint="waist" class="waist_servo"/>
    <position name="tail" joint="tail" class="tail_servo"/>
    <position name="root_yaw" joint="root_yaw" class="grm_servo"/>
  </actuator>

  <sensor>
    <actuatorfrc name="waist_torque" actuator="waist"/>
    <actuatorfrc name="tail_torque" actuator="tail"/>
    <actuatorfrc name="root_yaw_torque" actuator="root_yaw"/>
    <framepos name="posterior_pos" objtype="body" objname="posterior"/>
    <jointpos name="root_yaw_angle" joint="root_yaw"/>
    <jointpos name="waist_angle" joint="waist"/>
    <jointpos name="tail_angle" joint="tail"/>
  </sensor>

  <keyframe>
    <!-- Straight, unbent, running forward at V0 = 4 m/s (section 2D). -->
    <key name="home" qpos="0 0 0 0 0" qvel="4 0 0 0 0"/>
  </keyframe>
</mujoco>
