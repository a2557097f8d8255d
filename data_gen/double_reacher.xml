<!--
  Two identical two-link reachers pivoting on one point, seen from above (the study's
  "double reacher"): arm "a" lives in the upper half of the image (y > 0), arm "b", the same
  arm turned by 180 deg about the pivot, in the lower half (y < 0).

  Kinematics: as reacher2.xml (links 0.12 m, capsules of radius 0.01 m), end-effector sites
  "a_fingertip" and "b_fingertip".
  Limits (hinge ranges = the environment's state box, the same for both arms in their own
  frames): shoulder 15..105 deg, elbow 0..120 deg (bending one way only). Over this whole
  box the elbow and the fingertip stay at least 2.5 cm inside their own half (y >= 0.025 m
  for arm a, y <= -0.025 m for arm b), so the capsules never cross the x axis except at the
  shared pivot and the two arms never overlap. (Found by a grid search over boxes
  [lo, hi] x [0, e] for the largest area meeting that margin.)
  Physics constants as in reacher2.xml (damping 0.1 N m s/rad, gear 0.1 N m: terminal speed
  1 rad/s, 0.2 rad per full-torque step of 0.2 s), no gravity, no contacts, timestep 0.01 s,
  20 substeps per action (dt = 0.2 s; why: data_gen/reacher.py).
-->
<mujoco model="double_reacher">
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
    <geom name="surround" type="box" size="0.5 0.5 0.001" pos="0 0 -0.003" material="border"/>
    <geom name="floor" type="box" size="0.28 0.28 0.001" pos="0 0 -0.001" material="floor"/>
    <light name="light" pos="0 0 2" dir="0 0 -1" directional="true" castshadow="false"
           diffuse="0.2 0.2 0.2"/>
    <!-- Straight down, x to the right and y up in the image; frames |x|, |y| <= 0.31 m. -->
    <camera name="top" pos="0 0 0.75" xyaxes="1 0 0 0 1 0" fovy="45"/>
    <geom name="root" type="cylinder" size="0.015 0.01" pos="0 0 0.01" rgba="0.3 0.3 0.3 1"/>

    <body name="a_upper_arm" pos="0 0 0.02">
      <joint name="a_shoulder" range="15 105"/>
      <geom name="a_upper_arm" type="capsule" fromto="0 0 0 0.12 0 0" size="0.01" material="arm"/>
      <body name="a_forearm" pos="0.12 0 0">
        <joint name="a_elbow" range="0 120"/>
        <geom name="a_forearm" type="capsule" fromto="0 0 0 0.12 0 0" size="0.01" material="arm"/>
        <geom name="a_finger" type="sphere" pos="0.12 0 0" size="0.014" material="finger"/>
        <site name="a_fingertip" pos="0.12 0 0" size="0.005" group="3"/>
      </body>
    </body>
    <body name="b_upper_arm" pos="0 0 0.02" euler="0 0 180">
      <joint name="b_shoulder" range="15 105"/>
      <geom name="b_upper_arm" type="capsule" fromto="0 0 0 0.12 0 0" size="0.01" material="arm"/>
      <body name="b_forearm" pos="0.12 0 0">
        <joint name="b_elbow" range="0 120"/>
        <geom name="b_forearm" type="capsule" fromto="0 0 0 0.12 0 0" size="0.01" material="arm"/>
        <geom name="b_finger" type="sphere" pos="0.12 0 0" size="0.014" material="finger"/>
        <site name="b_fingertip" pos="0.12 0 0" size="0.005" group="3"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="a_shoulder" joint="a_shoulder"/>
    <motor name="a_elbow" joint="a_elbow"/>
    <motor name="b_shoulder" joint="b_shoulder"/>
    <motor name="b_elbow" joint="b_elbow"/>
  </actuator>
</mujoco>
