<!--
  Biomechanical model of a bipedal running lizard, Callisaurus draconoides (Kim, Kim, Park &
  Seo, PLOS ONE 2020, section 3, Fig 7, Table 2, appendix A2): 15 bodies, 33 DOFs.

  Units: SI throughout (m, kg, s, rad, N, N*m).

  Frames follow the paper's appendix A2 (and the authors' code): the root is the head; body1
  (anterior) runs from the head along its local +x, i.e. TAILWARD, body2 (posterior, the
  pelvis) from the waist, body3 (tail) from the tail joint. The anterior body's frame is turned
  by pi about z (quat "0 0 0 1"), so at root_yaw = 0 the lizard faces world +x and its left
  side is world +y. Left limbs sit on the local -y side. Shoulders and hips are z, x, y hinges
  (Rz Rx Ry, Eq 40-51), femur lateral, fore tibia and foot along local -x (headward), hind
  tibia and foot along local +x; with hip y = 90 deg the hind tibia hangs down.

  DOF order (the paper's q1..q33): root_x, root_y, root_yaw, waist, tail, then per leg
  (fore left, fore right, hind left, hind right) shoulder/hip z, x, y, knee, ankle z, x, y.

  Table 2 morphometrics: each link a homogeneous cylinder of the given length, width
  (diameter) and mass, centre of mass at its middle. Shoulders and hips sit on the body's
  sides (half the Table 2 width) at the link's middle (appendix A2 with shoulderX = pelvicX
  = 0). The authors' code morphology (lengths 55/44/80 mm, masses 4.4/2.76/2.0 g, offsets
  [0, 7, -6, 6] mm) is made from this file by lizard_mj.biomech.model.make_spec (MjSpec).

  Actuators: a PD position servo on every joint but the root slides (nu = 31), named like its
  joint; root_yaw's servo is the ground-reaction moment (GRM) that holds the pelvis yaw on
  20 deg sin(2 pi t / T). Gains: mjcf/README.md (derived from the joint-space inertia by
  make_spec; the values here are those for Table 2).

  Stance (weld-style, no slip; Eq 11's J_c of the foot's position and angle): the anchor, a
  mocap body, is put on the landing foot (toe position, foot orientation) at touch-down by
  lizard_mj.biomech.sim, and two connect equalities hold the toe and a point beside it on
  the foot's transverse axis (the ankle y axis) to it: the foot can neither slide nor turn
  about the vertical nor roll, and it pitches about the toe as Fig 8 has it. Their force and
  moment on the foot are the GRF and the GRM. The "connect" stance (the toe alone pinned, no
  ground moment) keeps the second equality off. The body moves in the horizontal plane at
  constant height; the ground (scene.xml) is placed by the simulator at z = 0 with the body
  plane at the hip height of the gait (section 3B).
-->
<mujoco model="lizard">
  <compiler angle="radian" autolimits="true" inertiafromgeom="true"/>

  <!-- T / 3000 per step (T = 0.03 s); the authors used T / 1000 (mjcf/README.md). -->
  <option timestep="1e-5" integrator="implicitfast" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>

  <asset>
    <material name="skin" rgba="0.55 0.62 0.40 1"/>
    <material name="pelvis" rgba="0.45 0.52 0.33 1"/>
    <material name="tail" rgba="0.62 0.66 0.45 1"/>
    <material name="leg" rgba="0.50 0.56 0.36 1"/>
    <material name="foot" rgba="0.35 0.38 0.25 1"/>
    <material name="anchor" rgba="0.9 0.2 0.2 0.6"/>
  </asset>

  <default>
    <default class="lizard">
      <geom type="cylinder" contype="0" conaffinity="0" group="1" material="skin"/>
      <joint type="hinge" damping="0" armature="0" frictionloss="0"/>
      <site size="0.0012" group="3"/>
      <position ctrllimited="false"/>
      <default class="root_slide">
        <joint type="slide"/>
      </default>
      <default class="body_joint">
        <joint axis="0 0 1" range="-1.0472 1.0472"/>
      </default>
      <default class="leg">
        <geom material="leg"/>
        <default class="shoulder_z"><joint range="-1.5708 1.5708"/></default>
        <default class="shoulder_x"><joint range="-1.5708 1.5708"/></default>
        <default class="shoulder_y"><joint range="-1.5708 1.5708"/></default>
        <default class="hip_z"><joint range="-1.5708 1.5708"/></default>
        <default class="hip_x"><joint range="-1.5708 1.5708"/></default>
        <default class="hip_y"><joint range="-0.5236 3.6652"/></default>
        <default class="knee"><joint range="-2.618 2.618"/></default>
        <default class="ankle_z"><joint armature="1e-9" range="-1.5708 1.5708"/></default>
        <default class="ankle_x"><joint armature="1e-9" range="-1.5708 1.5708"/></default>
        <default class="ankle_y"><joint armature="1e-9" range="-3.1416 3.1416"/></default>
        <default class="toe"><site rgba="0.1 0.1 0.1 1"/></default>
      </default>
      <!-- Stance: no slip; a stiff, critically damped constraint (mjcf/README.md). -->
      <equality solref="0.00002 1" solimp="0.9999 0.9999 0.001 0.5 2"/>
    </default>
  </default>

  <worldbody>
    <body name="hind_left_anchor" mocap="true" pos="0 0 0">
      <site name="hind_left_anchor" size="0.0015" material="anchor" group="2"/>
      <site name="hind_left_anchor_lateral" pos="0 0.013 0" size="0.0008" material="anchor" group="2"/>
    </body>
    <body name="hind_right_anchor" mocap="true" pos="0 0 0">
      <site name="hind_right_anchor" size="0.0015" material="anchor" group="2"/>
      <site name="hind_right_anchor_lateral" pos="0 0.013 0" size="0.0008" material="anchor" group="2"/>
    </body>

    <body name="anterior" pos="0 0 0.03" quat="0 0 0 1" childclass="lizard">
      <joint name="root_x" class="root_slide" axis="-1 0 0"/>
      <joint name="root_y" class="root_slide" axis="0 -1 0"/>
      <joint name="root_yaw" axis="0 0 1"/>
      <geom name="anterior" fromto="0 0 0 0.066 0 0" size="0.00825" mass="0.0036"/>
      <site name="head" pos="0 0 0"/>
      <body name="posterior" pos="0.066 0 0">
        <joint name="waist" class="body_joint"/>
        <geom name="posterior" fromto="0 0 0 0.042 0 0" size="0.0065" mass="0.0029" material="pelvis"/>
        <site name="pelvis" pos="0.021 0 0"/>
        <body name="tail" pos="0.042 0 0">
          <joint name="tail" class="body_joint"/>
          <geom name="tail" fromto="0 0 0 0.084 0 0" size="0.00225" mass="0.002" material="tail"/>
        </body>
          <body name="hind_left_femur" pos="0.021 -0.0065 0" childclass="leg">
            <joint name="hind_left_hip_z" class="hip_z" axis="0 0 1"/>
            <joint name="hind_left_hip_x" class="hip_x" axis="1 0 0"/>
            <joint name="hind_left_hip_y" class="hip_y" axis="0 1 0"/>
            <geom name="hind_left_femur" fromto="0 0 0 0 -0.019 0" size="0.00375" mass="0.00036"/>
            <body name="hind_left_tibia" pos="0 -0.019 0">
              <joint name="hind_left_knee" class="knee" axis="0 0 1"/>
              <geom name="hind_left_tibia" fromto="0 0 0 0.021 0 0" size="0.00225" mass="0.00018"/>
              <body name="hind_left_foot" pos="0.021 0 0">
                <joint name="hind_left_ankle_z" class="ankle_z" axis="0 0 1"/>
                <joint name="hind_left_ankle_x" class="ankle_x" axis="1 0 0"/>
                <joint name="hind_left_ankle_y" class="ankle_y" axis="0 1 0"/>
                <geom name="hind_left_foot" fromto="0 0 0 0.013 0 0" size="0.00175" mass="8e-05" material="foot"/>
                <site name="hind_left_toe" pos="0.013 0 0" class="toe"/>
                <site name="hind_left_toe_lateral" pos="0.013 0.013 0"/>
              </body>
            </body>
          </body>
          <body name="hind_right_femur" pos="0.021 0.0065 0" childclass="leg">
            <joint name="hind_right_hip_z" class="hip_z" axis="0 0 1"/>
            <joint name="hind_right_hip_x" class="hip_x" axis="1 0 0"/>
            <joint name="hind_right_hip_y" class="hip_y" axis="0 1 0"/>
            <geom name="hind_right_femur" fromto="0 0 0 0 0.019 0" size="0.00375" mass="0.00036"/>
            <body name="hind_right_tibia" pos="0 0.019 0">
              <joint name="hind_right_knee" class="knee" axis="0 0 1"/>
              <geom name="hind_right_tibia" fromto="0 0 0 0.021 0 0" size="0.00225" mass="0.00018"/>
              <body name="hind_right_foot" pos="0.021 0 0">
                <joint name="hind_right_ankle_z" class="ankle_z" axis="0 0 1"/>
                <joint name="hind_right_ankle_x" class="ankle_x" axis="1 0 0"/>
                <joint name="hind_right_ankle_y" class="ankle_y" axis="0 1 0"/>
                <geom name="hind_right_foot" fromto="0 0 0 0.013 0 0" size="0.00175" mass="8e-05" material="foot"/>
                <site name="hind_right_toe" pos="0.013 0 0" class="toe"/>
                <site name="hind_right_toe_lateral" pos="0.013 0.013 0"/>
              </body>
            </body>
          </body>
      </body>
        <body name="fore_left_femur" pos="0.033 -0.00825 0" childclass="leg">
          <joint name="fore_left_shoulder_z" class="shoulder_z" axis="0 0 1"/>
          <joint name="fore_left_shoulder_x" class="shoulder_x" axis="1 0 0"/>
          <joint name="fore_left_shoulder_y" class="shoulder_y" axis="0 1 0"/>
          <geom name="fore_left_femur" fromto="0 0 0 0 -0.016 0" size="0.002" mass="0.00011"/>
          <body name="fore_left_tibia" pos="0 -0.016 0">
            <joint name="fore_left_knee" class="knee" axis="0 0 1"/>
            <geom name="fore_left_tibia" fromto="0 0 0 -0.012 0 0" size="0.0015" mass="6e-05"/>
            <body name="fore_left_foot" pos="-0.012 0 0">
              <joint name="fore_left_ankle_z" class="ankle_z" axis="0 0 1"/>
              <joint name="fore_left_ankle_x" class="ankle_x" axis="1 0 0"/>
              <joint name="fore_left_ankle_y" class="ankle_y" axis="0 1 0"/>
              <geom name="fore_left_foot" fromto="0 0 0 -0.015 0 0" size="0.0015" mass="3e-05" material="foot"/>
              <site name="fore_left_toe" pos="-0.015 0 0" class="toe"/>
            </body>
          </body>
        </body>
        <body name="fore_right_femur" pos="0.033 0.00825 0" childclass="leg">
          <joint name="fore_right_shoulder_z" class="shoulder_z" axis="0 0 1"/>
          <joint name="fore_right_shoulder_x" class="shoulder_x" axis="1 0 0"/>
          <joint name="fore_right_shoulder_y" class="shoulder_y" axis="0 1 0"/>
          <geom name="fore_right_femur" fromto="0 0 0 0 0.016 0" size="0.002" mass="0.00011"/>
          <body name="fore_right_tibia" pos="0 0.016 0">
            <joint name="fore_right_knee" class="knee" axis="0 0 1"/>
            <geom name="fore_right_tibia" fromto="0 0 0 -0.012 0 0" size="0.0015" mass="6e-05"/>
            <body name="fore_right_foot" pos="-0.012 0 0">
              <joint name="fore_right_ankle_z" class="ankle_z" axis="0 0 1"/>
              <joint name="fore_right_ankle_x" class="ankle_x" axis="1 0 0"/>
              <joint name="fore_right_ankle_y" class="ankle_y" axis="0 1 0"/>
              <geom name="fore_right_foot" fromto="0 0 0 -0.015 0 0" size="0.0015" mass="3e-05" material="foot"/>
              <site name="fore_right_toe" pos="-0.015 0 0" class="toe"/>
            </body>
          </body>
        </body>
    </body>
  </worldbody>

  <equality>
    <connect name="hind_left_stance" site1="hind_left_toe" site2="hind_left_anchor"
             active="false" class="lizard"/>
    <connect name="hind_right_stance" site1="hind_right_toe" site2="hind_right_anchor"
             active="false" class="lizard"/>
    <!-- With the point beside the toe on the foot's transverse axis held too, the foot keeps
         its heading and roll (the ground's twisting moment, the GRM) and pitches about the
         toe only (Fig 8); active only in the weld stance. -->
    <connect name="hind_left_stance_twist" site1="hind_left_toe_lateral"
             site2="hind_left_anchor_lateral" active="false" class="lizard"/>
    <connect name="hind_right_stance_twist" site1="hind_right_toe_lateral"
             site2="hind_right_anchor_lateral" active="false" class="lizard"/>
  </equality>

  <actuator>
    <position name="root_yaw" joint="root_yaw" kp="189.4" kv="0.2526" class="lizard"/>
    <position name="waist" joint="waist" kp="40.71" kv="0.05428" class="lizard"/>
    <position name="tail" joint="tail" kp="10.59" kv="0.01412" class="lizard"/>
    <position name="fore_left_shoulder_z" joint="fore_left_shoulder_z" kp="0.1067" kv="0.0001423" class="lizard"/>
    <position name="fore_left_shoulder_x" joint="fore_left_shoulder_x" kp="0.07344" kv="9.791e-05" class="lizard"/>
    <position name="fore_left_shoulder_y" joint="fore_left_shoulder_y" kp="0.03402" kv="4.536e-05" class="lizard"/>
    <position name="fore_left_knee" joint="fore_left_knee" kp="0.03353" kv="4.47e-05" class="lizard"/>
    <position name="fore_left_ankle_z" joint="fore_left_ankle_z" kp="0.00735" kv="9.801e-06" class="lizard"/>
    <position name="fore_left_ankle_x" joint="fore_left_ankle_x" kp="0.002326" kv="3.101e-06" class="lizard"/>
    <position name="fore_left_ankle_y" joint="fore_left_ankle_y" kp="0.00735" kv="9.801e-06" class="lizard"/>
    <position name="fore_right_shoulder_z" joint="fore_right_shoulder_z" kp="0.1067" kv="0.0001423" class="lizard"/>
    <position name="fore_right_shoulder_x" joint="fore_right_shoulder_x" kp="0.07344" kv="9.791e-05" class="lizard"/>
    <position name="fore_right_shoulder_y" joint="fore_right_shoulder_y" kp="0.03402" kv="4.536e-05" class="lizard"/>
    <position name="fore_right_knee" joint="fore_right_knee" kp="0.03353" kv="4.47e-05" class="lizard"/>
    <position name="fore_right_ankle_z" joint="fore_right_ankle_z" kp="0.00735" kv="9.801e-06" class="lizard"/>
    <position name="fore_right_ankle_x" joint="fore_right_ankle_x" kp="0.002326" kv="3.101e-06" class="lizard"/>
    <position name="fore_right_ankle_y" joint="fore_right_ankle_y" kp="0.00735" kv="9.801e-06" class="lizard"/>
    <position name="hind_left_hip_z" joint="hind_left_hip_z" kp="10.48" kv="0.01398" class="lizard"/>
    <position name="hind_left_hip_x" joint="hind_left_hip_x" kp="29.52" kv="0.03937" class="lizard"/>
    <position name="hind_left_hip_y" joint="hind_left_hip_y" kp="22.92" kv="0.03055" class="lizard"/>
    <position name="hind_left_knee" joint="hind_left_knee" kp="20.98" kv="0.02797" class="lizard"/>
    <position name="hind_left_ankle_z" joint="hind_left_ankle_z" kp="1.935" kv="0.002581" class="lizard"/>
    <position name="hind_left_ankle_x" joint="hind_left_ankle_x" kp="1.935" kv="0.002581" class="lizard"/>
    <position name="hind_left_ankle_y" joint="hind_left_ankle_y" kp="0.01253" kv="1.67e-05" class="lizard"/>
    <position name="hind_right_hip_z" joint="hind_right_hip_z" kp="10.48" kv="0.01398" class="lizard"/>
    <position name="hind_right_hip_x" joint="hind_right_hip_x" kp="29.52" kv="0.03937" class="lizard"/>
    <position name="hind_right_hip_y" joint="hind_right_hip_y" kp="22.92" kv="0.03055" class="lizard"/>
    <position name="hind_right_knee" joint="hind_right_knee" kp="20.98" kv="0.02797" class="lizard"/>
    <position name="hind_right_ankle_z" joint="hind_right_ankle_z" kp="1.935" kv="0.002581" class="lizard"/>
    <position name="hind_right_ankle_x" joint="hind_right_ankle_x" kp="1.935" kv="0.002581" class="lizard"/>
    <position name="hind_right_ankle_y" joint="hind_right_ankle_y" kp="0.01253" kv="1.67e-05" class="lizard"/>
  </actuator>

  <sensor>
    <framepos name="hind_left_toe" objtype="site" objname="hind_left_toe"/>
    <framepos name="hind_right_toe" objtype="site" objname="hind_right_toe"/>
    <subtreecom name="com" body="anterior"/>
    <subtreelinvel name="com_vel" body="anterior"/>
    <framepos name="pelvis" objtype="site" objname="pelvis"/>
    <actuatorfrc name="root_yaw_torque" actuator="root_yaw"/>
    <actuatorfrc name="waist_torque" actuator="waist"/>
    <actuatorfrc name="tail_torque" actuator="tail"/>
    <actuatorfrc name="fore_left_shoulder_z_torque" actuator="fore_left_shoulder_z"/>
    <actuatorfrc name="fore_left_shoulder_x_torque" actuator="fore_left_shoulder_x"/>
    <actuatorfrc name="fore_left_shoulder_y_torque" actuator="fore_left_shoulder_y"/>
    <actuatorfrc name="fore_left_knee_torque" actuator="fore_left_knee"/>
    <actuatorfrc name="fore_left_ankle_z_torque" actuator="fore_left_ankle_z"/>
    <actuatorfrc name="fore_left_ankle_x_torque" actuator="fore_left_ankle_x"/>
    <actuatorfrc name="fore_left_ankle_y_torque" actuator="fore_left_ankle_y"/>
    <actuatorfrc name="fore_right_shoulder_z_torque" actuator="fore_right_shoulder_z"/>
    <actuatorfrc name="fore_right_shoulder_x_torque" actuator="fore_right_shoulder_x"/>
    <actuatorfrc name="fore_right_shoulder_y_torque" actuator="fore_right_shoulder_y"/>
    <actuatorfrc name="fore_right_knee_torque" actuator="fore_right_knee"/>
    <actuatorfrc name="fore_right_ankle_z_torque" actuator="fore_right_ankle_z"/>
    <actuatorfrc name="fore_right_ankle_x_torque" actuator="fore_right_ankle_x"/>
    <actuatorfrc name="fore_right_ankle_y_torque" actuator="fore_right_ankle_y"/>
    <actuatorfrc name="hind_left_hip_z_torque" actuator="hind_left_hip_z"/>
    <actuatorfrc name="hind_left_hip_x_torque" actuator="hind_left_hip_x"/>
    <actuatorfrc name="hind_left_hip_y_torque" actuator="hind_left_hip_y"/>
    <actuatorfrc name="hind_left_knee_torque" actuator="hind_left_knee"/>
    <actuatorfrc name="hind_left_ankle_z_torque" actuator="hind_left_ankle_z"/>
    <actuatorfrc name="hind_left_ankle_x_torque" actuator="hind_left_ankle_x"/>
    <actuatorfrc name="hind_left_ankle_y_torque" actuator="hind_left_ankle_y"/>
    <actuatorfrc name="hind_right_hip_z_torque" actuator="hind_right_hip_z"/>
    <actuatorfrc name="hind_right_hip_x_torque" actuator="hind_right_hip_x"/>
    <actuatorfrc name="hind_right_hip_y_torque" actuator="hind_right_hip_y"/>
    <actuatorfrc name="hind_right_knee_torque" actuator="hind_right_knee"/>
    <actuatorfrc name="hind_right_ankle_z_torque" actuator="hind_right_ankle_z"/>
    <actuatorfrc name="hind_right_ankle_x_torque" actuator="hind_right_ankle_x"/>
    <actuatorfrc name="hind_right_ankle_y_torque" actuator="hind_right_ankle_y"/>
  </sensor>

  <keyframe>
    <!-- Standing still in the paper-morphology posture of Table 3 at t = 0 (legs hanging). -->
    <key name="home" qpos="0 0 0 0 0  0 0 1.5708 0 0 0 0.7854  0 0 1.5708 0 0 0 0.7854
                           0 0 0 0 0 0 0  0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
