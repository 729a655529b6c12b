<!-- humanoid30: 15 bodies named by the required Unity Mecanim bones, 30 actuated hinge DOF, free
     root; 70 kg, 1.75 m, Z up, facing +X, T-pose at zero angles. Written by make_mjcf.py from
     Winter (2009) Table 4.1; see that script for the sources and the gain rule. -->
<mujoco model="humanoid30">
  <compiler angle="degree" autolimits="true"/>
  <option timestep="0.004166666666666667" integrator="implicitfast" solver="Newton" iterations="30"
          ls_iterations="10">
    <flag warmstart="enable"/>
  </option>
  <size memory="4M"/>
  <default>
    <joint limited="true" armature="0.02" damping="0.5" stiffness="0"/>
    <geom condim="3" friction="1.0 0.02 0.002" solref="0.01 1" solimp="0.9 0.95 0.001"/>
    <default class="limb">
      <geom contype="2" conaffinity="1" rgba="0.72 0.62 0.52 1"/>
    </default>
    <default class="foot">
      <geom contype="2" conaffinity="1" rgba="0.3 0.3 0.35 1" friction="1.2 0.02 0.002"/>
    </default>
    <default class="world">
      <geom contype="1" conaffinity="2" rgba="0.55 0.6 0.55 1"/>
    </default>
  </default>
  <worldbody>
    <light name="sun" pos="0 0 4" dir="0 0 -1" directional="true"/>
    <geom name="ground" class="world" type="plane" size="50 50 0.1"/>
    <body name="Hips" pos="0 0 0.975">
      <freejoint name="root"/>
      <geom class="limb" name="Hips_geom0" type="box" mass="9.94" size="0.085 0.135 0.075" pos="0 0 0"/>
      <body name="Spine" pos="0 0 0.08">
        <joint name="Spine_bend" axis="0 1 0" range="-25 60"/>
        <joint name="Spine_side" axis="1 0 0" range="-30 30"/>
        <joint name="Spine_twist" axis="0 0 1" range="-40 40"/>
        <geom class="limb" name="Spine_geom0" type="capsule" mass="11.1825" fromto="0 -0.07 0.12 0 0.07 0.12" size="0.11"/>
        <geom class="limb" name="Spine_geom1" type="capsule" mass="13.6675" fromto="0 -0.1 0.3 0 0.1 0.3" size="0.12"/>
        <body name="Head" pos="0 0 0.45">
          <joint name="Head_nod" axis="0 1 0" range="-40 55"/>
          <joint name="Head_tilt" axis="1 0 0" range="-35 35"/>
          <joint name="Head_turn" axis="0 0 1" range="-70 70"/>
          <geom class="limb" name="Head_geom0" type="capsule" mass="1.134" fromto="0 0 0 0 0 0.06" size="0.05"/>
          <geom class="limb" name="Head_geom1" type="sphere" mass="4.536" pos="0.01 0 0.13" size="0.105"/>
        </body>
        <body name="LeftUpperArm" pos="0 0.19 0.37">
          <joint name="LeftUpperArm_updown" axis="1 0 0" range="-88 100"/>
          <joint name="LeftUpperArm_frontback" axis="0 0 -1" range="-40 110"/>
          <joint name="LeftUpperArm_twist" axis="0 1 0" range="-80 80"/>
          <geom class="limb" name="LeftUpperArm_geom0" type="capsule" mass="1.96" fromto="0 0.03 0 0 0.2955 0" size="0.045"/>
          <body name="LeftLowerArm" pos="0 0.3255 0">
            <joint name="LeftLowerArm_flex" axis="0 0 -1" range="0 145"/>
            <geom class="limb" name="LeftLowerArm_geom0" type="capsule" mass="1.12" fromto="0 0.02 0 0 0.24 0" size="0.038"/>
            <body name="LeftHand" pos="0 0.2555 0">
              <joint name="LeftHand_updown" axis="1 0 0" range="-70 70"/>
              <joint name="LeftHand_inout" axis="0 0 -1" range="-30 30"/>
              <joint name="LeftHand_twist" axis="0 1 0" range="-80 80"/>
              <geom class="limb" name="LeftHand_geom0" type="box" mass="0.42" pos="0 0.085 0" size="0.045 0.07 0.02"/>
            </body>
          </body>
        </body>
        <body name="RightUpperArm" pos="0 -0.19 0.37">
          <joint name="RightUpperArm_updown" axis="-1 0 0" range="-88 100"/>
          <joint name="RightUpperArm_frontback" axis="0 0 1" range="-40 110"/>
          <joint name="RightUpperArm_twist" axis="0 1 0" range="-80 80"/>
          <geom class="limb" name="RightUpperArm_geom0" type="capsule" mass="1.96" fromto="0 -0.03 0 0 -0.2955 0" size="0.045"/>
          <body name="RightLowerArm" pos="0 -0.3255 0">
            <joint name="RightLowerArm_flex" axis="0 0 1" range="0 145"/>
            <geom class="limb" name="RightLowerArm_geom0" type="capsule" mass="1.12" fromto="0 -0.02 0 0 -0.24 0" size="0.038"/>
            <body name="RightHand" pos="0 -0.2555 0">
              <joint name="RightHand_updown" axis="-1 0 0" range="-70 70"/>
              <joint name="RightHand_inout" axis="0 0 1" range="-30 30"/>
              <joint name="RightHand_twist" axis="0 1 0" range="-80 80"/>
              <geom class="limb" name="RightHand_geom0" type="box" mass="0.42" pos="0 -0.085 0" size="0.045 0.07 0.02"/>
            </body>
          </body>
        </body>
      </body>
      <body name="LeftUpperLeg" pos="0 0.09 -0.065">
        <joint name="LeftUpperLeg_flex" axis="0 -1 0" range="-25 120"/>
        <joint name="LeftUpperLeg_abduct" axis="1 0 0" range="-25 45"/>
        <joint name="LeftUpperLeg_twist" axis="0 0 1" range="-35 35"/>
        <geom class="limb" name="LeftUpperLeg_geom0" type="capsule" mass="7" fromto="0 0 -0.03 0 0 -0.39505" size="0.07"/>
        <body name="LeftLowerLeg" pos="0 0 -0.42505">
          <joint name="LeftLowerLeg_flex" axis="0 1 0" range="0 145"/>
          <geom class="limb" name="LeftLowerLeg_geom0" type="capsule" mass="3.255" fromto="0 0 -0.03 0 0 -0.385" size="0.05"/>
          <body name="LeftFoot" pos="0 0 -0.425">
            <joint name="LeftFoot_flex" axis="0 1 0" range="-35 50"/>
            <geom class="foot" name="LeftFoot_geom0" type="box" mass="1.015" pos="0.07 0 -0.04" size="0.13 0.045 0.03"/>
          </body>
        </body>
      </body>
      <body name="RightUpperLeg" pos="0 -0.09 -0.065">
        <joint name="RightUpperLeg_flex" axis="0 -1 0" range="-25 120"/>
        <joint name="RightUpperLeg_abduct" axis="-1 0 0" range="-25 45"/>
        <joint name="RightUpperLeg_twist" axis="0 0 -1" range="-35 35"/>
        <geom class="limb" name="RightUpperLeg_geom0" type="capsule" mass="7" fromto="0 0 -0.03 0 0 -0.39505" size="0.07"/>
        <body name="RightLowerLeg" pos="0 0 -0.42505">
          <joint name="RightLowerLeg_flex" axis="0 1 0" range="0 145"/>
          <geom class="limb" name="RightLowerLeg_geom0" type="capsule" mass="3.255" fromto="0 0 -0.03 0 0 -0.385" size="0.05"/>
          <body name="RightFoot" pos="0 0 -0.425">
            <joint name="RightFoot_flex" axis="0 1 0" range="-35 50"/>
            <geom class="foot" name="RightFoot_geom0" type="box" mass="1.015" pos="0.07 0 -0.04" size="0.13 0.045 0.03"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="Spine_bend" joint="Spine_bend" kp="1500" kv="161.3" forcelimited="true" forcerange="-100 100"/>
    <position name="Spine_side" joint="Spine_side" kp="1500" kv="198.8" forcelimited="true" forcerange="-100 100"/>
    <position name="Spine_twist" joint="Spine_twist" kp="500" kv="69.99" forcelimited="true" forcerange="-100 100"/>
    <position name="Head_nod" joint="Head_nod" kp="150" kv="8.501" forcelimited="true" forcerange="-100 100"/>
    <position name="Head_tilt" joint="Head_tilt" kp="150" kv="8.485" forcelimited="true" forcerange="-100 100"/>
    <position name="Head_turn" joint="Head_turn" kp="80" kv="3.654" forcelimited="true" forcerange="-100 100"/>
    <position name="LeftUpperArm_updown" joint="LeftUpperArm_updown" kp="200" kv="20.34" forcelimited="true" forcerange="-100 100"/>
    <position name="LeftUpperArm_frontback" joint="LeftUpperArm_frontback" kp="200" kv="20.34" forcelimited="true" forcerange="-100 100"/>
    <position name="LeftUpperArm_twist" joint="LeftUpperArm_twist" kp="60" kv="2.351" forcelimited="true" forcerange="-100 100"/>
    <position name="LeftLowerArm_flex" joint="LeftLowerArm_flex" kp="100" kv="6.194" forcelimited="true" forcerange="-100 100"/>
    <position name="LeftHand_updown" joint="LeftHand_updown" kp="20" kv="1.379" forcelimited="true" forcerange="-100 100"/>
    <position name="LeftHand_inout" joint="LeftHand_inout" kp="20" kv="1.386" forcelimited="true" forcerange="-100 100"/>
    <position name="LeftHand_twist" joint="LeftHand_twist" kp="15" kv="1.105" forcelimited="true" forcerange="-100 100"/>
    <position name="RightUpperArm_updown" joint="RightUpperArm_updown" kp="200" kv="20.34" forcelimited="true" forcerange="-100 100"/>
    <position name="RightUpperArm_frontback" joint="RightUpperArm_frontback" kp="200" kv="20.34" forcelimited="true" forcerange="-100 100"/>
    <position name="RightUpperArm_twist" joint="RightUpperArm_twist" kp="60" kv="2.351" forcelimited="true" forcerange="-100 100"/>
    <position name="RightLowerArm_flex" joint="RightLowerArm_flex" kp="100" kv="6.194" forcelimited="true" forcerange="-100 100"/>
    <position name="RightHand_updown" joint="RightHand_updown" kp="20" kv="1.379" forcelimited="true" forcerange="-100 100"/>
    <position name="RightHand_inout" joint="RightHand_inout" kp="20" kv="1.386" forcelimited="true" forcerange="-100 100"/>
    <position name="RightHand_twist" joint="RightHand_twist" kp="15" kv="1.105" forcelimited="true" forcerange="-100 100"/>
    <position name="LeftUpperLeg_flex" joint="LeftUpperLeg_flex" kp="1500" kv="125.8" forcelimited="true" forcerange="-100 100"/>
    <position name="LeftUpperLeg_abduct" joint="LeftUpperLeg_abduct" kp="1500" kv="125.5" forcelimited="true" forcerange="-100 100"/>
    <position name="LeftUpperLeg_twist" joint="LeftUpperLeg_twist" kp="300" kv="7.882" forcelimited="true" forcerange="-100 100"/>
    <position name="LeftLowerLeg_flex" joint="LeftLowerLeg_flex" kp="1500" kv="51.45" forcelimited="true" forcerange="-100 100"/>
    <position name="LeftFoot_flex" joint="LeftFoot_flex" kp="1200" kv="12.51" forcelimited="true" forcerange="-100 100"/>
    <position name="RightUpperLeg_flex" joint="RightUpperLeg_flex" kp="1500" kv="125.8" forcelimited="true" forcerange="-100 100"/>
    <position name="RightUpperLeg_abduct" joint="RightUpperLeg_abduct" kp="1500" kv="125.5" forcelimited="true" forcerange="-100 100"/>
    <position name="RightUpperLeg_twist" joint="RightUpperLeg_twist" kp="300" kv="7.882" forcelimited="true" forcerange="-100 100"/>
    <position name="RightLowerLeg_flex" joint="RightLowerLeg_flex" kp="1500" kv="51.45" forcelimited="true" forcerange="-100 100"/>
    <position name="RightFoot_flex" joint="RightFoot_flex" kp="1200" kv="12.51" forcelimited="true" forcerange="-100 100"/>
  </actuator>
</mujoco>
