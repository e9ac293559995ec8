<!--
  The seed's Walker (ML-Agents' Walker) at human proportions: 1.70 m, 70 kg.

  16 bodies, 13 actuated joints, 26 hinge DoFs; hands are fixed to the forearms.
  The descriptor walker.yaml names the actuated joints with their gains and
  torque limits; Anima adds the PD actuators and the contact sensors from it
  (anima.physics.model.character_spec).  Conventions: x forward, y left,
  z up.  With every joint angle at 0 the character stands upright, arms hanging,
  feet flat; anima.physics.model.build places it on the ground.

  Contacts: character geoms (class "walker") have contype=1 conaffinity=0, scene
  geoms contype=0 conaffinity=1, so the character collides with the world only.
  This file holds only the character; anima.scenes adds the world.

  Key heights (pelvis origin at 1.00): ankle 0.08, knee 0.51, hip 0.94,
  shoulder 1.44, neck 1.48, top of the head 1.70; centre of mass 0.99.
  Masses (kg): pelvis 10, spine 7, chest 15, head 5, thigh 8, shin 3.6,
  foot 1.1, upper arm 2, forearm 1.3, hand 0.5: 70 in all.

  Physics: implicitfast, so that the actuators' damping (kv) is integrated
  implicitly and stays stable at sim_dt 0.005 with light distal segments;
  Newton with a small iteration cap (it converges in 1-2 iterations on
  average here; the cap only bounds the rare hard step); dense Jacobians
  (nv is 32). Joint armature (0.02, feet 0.04) and a little passive damping
  (1 N·m·s/rad) keep limp joints (strength 0) well behaved. Gains: kp =
  2 x torque limit (ML-Agents' Walker ratio), kv = 0.1 x torque limit; the
  ankles kp = 5 x limit, so that standing upright on PD alone is stable.
-->
<mujoco model="walker">
  <compiler angle="degree" autolimits="true"/>

  <option timestep="0.005" integrator="implicitfast" solver="Newton" iterations="6"
          ls_iterations="6" tolerance="1e-6" cone="pyramidal" jacobian="dense">
    <flag energy="disable" filterparent="enable"/>
  </option>

  <visual>
    <global offwidth="1280" offheight="720"/>
  </visual>

  <default>
    <default class="walker">
      <joint type="hinge" armature="0.02" damping="1" limited="true"/>
      <geom contype="1" conaffinity="0" condim="3" friction="1 0.02 0.001"
            solref="0.015 1" rgba="0.80 0.60 0.45 1"/>
      <default class="foot">
        <joint armature="0.04"/>
        <geom rgba="0.25 0.25 0.30 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="pelvis" childclass="walker" pos="0 0 1.0">
      <freejoint name="root"/>
      <camera name="track" mode="trackcom" pos="0 -4 0.3" xyaxes="1 0 0 0 0.2 1"/>
      <geom name="pelvis" type="capsule" fromto="0 -0.08 0  0 0.08 0" size="0.09" mass="10"/>

      <body name="spine" pos="0 0 0.10">
        <joint name="spine_flex" axis="0 1 0" range="-20 20"/>
        <joint name="spine_twist" axis="0 0 1" range="-20 20"/>
        <joint name="spine_bend" axis="1 0 0" range="-15 15"/>
        <geom name="spine" type="capsule" fromto="0 -0.07 0.04  0 0.07 0.04" size="0.08" mass="7"/>

        <body name="chest" pos="0 0 0.14">
          <joint name="chest_flex" axis="0 1 0" range="-20 20"/>
          <joint name="chest_twist" axis="0 0 1" range="-20 20"/>
          <joint name="chest_bend" axis="1 0 0" range="-15 15"/>
          <geom name="chest" type="capsule" fromto="0 -0.08 0.11  0 0.08 0.11" size="0.11" mass="15"/>

          <body name="head" pos="0 0 0.24">
            <joint name="head_flex" axis="0 -1 0" range="-30 10"/>
            <joint name="head_twist" axis="0 0 1" range="-20 20"/>
            <geom name="neck" type="capsule" fromto="0 0 0  0 0 0.05" size="0.045" mass="1"/>
            <geom name="head" type="sphere" pos="0.01 0 0.12" size="0.10" mass="4"/>
          </body>

          <body name="left_upper_arm" pos="0 0.20 0.20">
            <joint name="left_upper_arm_flex" axis="0 -1 0" range="-60 120"/>
            <joint name="left_upper_arm_abduct" axis="1 0 0" range="-100 100"/>
            <geom name="left_upper_arm" type="capsule" fromto="0 0 0  0 0 -0.25" size="0.045" mass="2"/>
            <body name="left_forearm" pos="0 0 -0.29">
              <joint name="left_forearm_flex" axis="0 -1 0" range="0 160"/>
              <geom name="left_forearm" type="capsule" fromto="0 0 0  0 0 -0.22" size="0.038" mass="1.3"/>
              <body name="left_hand" pos="0 0 -0.27">
                <geom name="left_hand" type="capsule" fromto="0 0 0  0 0 -0.06" size="0.04" mass="0.5"/>
              </body>
            </body>
          </body>

          <body name="right_upper_arm" pos="0 -0.20 0.20">
            <joint name="right_upper_arm_flex" axis="0 -1 0" range="-60 120"/>
            <joint name="right_upper_arm_abduct" axis="1 0 0" range="-100 100"/>
            <geom name="right_upper_arm" type="capsule" fromto="0 0 0  0 0 -0.25" size="0.045" mass="2"/>
            <body name="right_forearm" pos="0 0 -0.29">
              <joint name="right_forearm_flex" axis="0 -1 0" range="0 160"/>
              <geom name="right_forearm" type="capsule" fromto="0 0 0  0 0 -0.22" size="0.038" mass="1.3"/>
              <body name="right_hand" pos="0 0 -0.27">
                <geom name="right_hand" type="capsule" fromto="0 0 0  0 0 -0.06" size="0.04" mass="0.5"/>
              </body>
            </body>
          </body>
        </body>
      </body>

      <body name="left_thigh" pos="0 0.09 -0.06">
        <joint name="left_thigh_flex" axis="0 1 0" range="-90 60"/>
        <joint name="left_thigh_abduct" axis="1 0 0" range="-40 40"/>
        <geom name="left_thigh" type="capsule" fromto="0 0 -0.02  0 0 -0.39" size="0.07" mass="8"/>
        <body name="left_shin" pos="0 0 -0.43">
          <joint name="left_shin_flex" axis="0 1 0" range="0 120"/>
          <geom name="left_shin" type="capsule" fromto="0 0 -0.02  0 0 -0.34" size="0.05" mass="3.6"/>
          <body name="left_foot" childclass="foot" pos="0 0 -0.43">
            <joint name="left_foot_flex" axis="0 1 0" range="-20 20"/>
            <joint name="left_foot_invert" axis="1 0 0" range="-20 20"/>
            <joint name="left_foot_twist" axis="0 0 1" range="-20 20"/>
            <geom name="left_foot" type="box" pos="0.05 0 -0.05" size="0.125 0.05 0.03" mass="1.1"/>
          </body>
        </body>
      </body>

      <body name="right_thigh" pos="0 -0.09 -0.06">
        <joint name="right_thigh_flex" axis="0 1 0" range="-90 60"/>
        <joint name="right_thigh_abduct" axis="1 0 0" range="-40 40"/>
        <geom name="right_thigh" type="capsule" fromto="0 0 -0.02  0 0 -0.39" size="0.07" mass="8"/>
        <body name="right_shin" pos="0 0 -0.43">
          <joint name="right_shin_flex" axis="0 1 0" range="0 120"/>
          <geom name="right_shin" type="capsule" fromto="0 0 -0.02  0 0 -0.34" size="0.05" mass="3.6"/>
          <body name="right_foot" childclass="foot" pos="0 0 -0.43">
            <joint name="right_foot_flex" axis="0 1 0" range="-20 20"/>
            <joint name="right_foot_invert" axis="1 0 0" range="-20 20"/>
            <joint name="right_foot_twist" axis="0 0 1" range="-20 20"/>
            <geom name="right_foot" type="box" pos="0.05 0 -0.05" size="0.125 0.05 0.03" mass="1.1"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
