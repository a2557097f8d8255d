<!--
  Three-link planar reacher seen from above: reacher2 with a third identical link (the
  study's "three-jointed reacher").

  Kinematics: three links of 0.12 m (capsules of radius 0.01 m), end-effector site
  "fingertip" at the end of the third: reach 0.36 m.
  Limits (hinge ranges = the environment's state box): shoulder +-160 deg; elbow and wrist
  both bend one way only, 0..110 deg. With both at most 110 deg the centre line of the third
  link stays at least 3.8 cm from the first one (2 cm would make the capsules touch), so the
  arm never folds onto itself; at 120 deg each the links would meet.
  Physics constants as in reacher2.xml (damping 0.1 N m s/rad, gear 0.1 N m: terminal speed
  1 rad/s, 0.25 rad per full-torque step of 0.25 s), no gravity, no contacts, timestep 0.01 s,
  25 substeps per action (dt = 0.25 s; why: data_gen/reacher.py).
-->
<mujoco model="reacher3">
  <compiler angle="degree"/>
  <option timestep="0.01" gravity="0 0 0" integrator="implicitfast"/>

  <visual>
    <quality shadowsize="0" offsamples="0"/>
    <global offwidth="64" offheight="64"/>
    <headlight ambient="0.3 0.3 0.3" diffuse="0.5 0.5 0.5" specular="0 0 0"/>
  </visual>

  <default>
    <joint type="hinge" axis="0 0 1" limited="true" damping="0.1" armature="1e-4"/>
    <geom contype="0" conaffinity="0"/>
    <motor gear="0.1" ctrlrange="-1 1" ctrllimited="true"/>
  </default>

  <asset>
    <material name="floor" rgba="0.85 0.85 0.85 1" specular="0"/>
    <material name="border" rgba="0.15 0.15 0.2 1" specular="0"/>
    <material name="arm" rgba="0.7 0.5 0.3 1"/>
    <material name="finger" rgba="0.9 0.15 0.1 1"/>
  </asset>

  <worldbody>
    <!-- Boxes, not planes: a plane is drawn as a fine grid, 3x slower in software GL. -->
    <geom name="surround" type="box" size="0.6 0.6 0.001" pos="0 0 -0.003" material="border"/>
    <geom name="floor" type="box" size="0.39 0.39 0.001" pos="0 0 -0.001" material="floor"/>
    <light name="light" pos="0 0 2" dir="0 0 -1" directional="true" castshadow="false"
           diffuse="0.2 0.2 0.2"/>
    <!-- Straight down, x to the right and y up in the image; frames |x|, |y| <= 0.41 m. -->
    <camera name="top" pos="0 0 1.0" xyaxes="1 0 0 0 1 0" fovy="45"/>
    <geom name="root" type="cylinder" size="0.015 0.01" pos="0 0 0.01" rgba="0.3 0.3 0.3 1"/>

    <body name="upper_arm" pos="0 0 0.02">
      <joint name="shoulder" range="-160 160"/>
      <geom name="upper_arm" type="capsule" fromto="0 0 0 0.12 0 0" size="0.01" material="arm"/>
      <body name="forearm" pos="0.12 0 0">
        <joint name="elbow" range="0 110"/>
        <geom name="forearm" type="capsule" fromto="0 0 0 0.12 0 0" size="0.01" material="arm"/>
        <body name="hand" pos="0.12 0 0">
          <joint name="wrist" range="0 110"/>
          <geom name="hand" type="capsule" fromto="0 0 0 0.12 0 0" size="0.01" material="arm"/>
          <geom name="finger" type="sphere" pos="0.12 0 0" size="0.014" material="finger"/>
          <site name="fingertip" pos="0.12 0 0" size="0.005" group="3"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="shoulder" joint="shoulder"/>
    <motor name="elbow" joint="elbow"/>
    <motor name="wrist" joint="wrist"/>
  </actuator>
</mujoco>
