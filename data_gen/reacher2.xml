<!--
  Two-link planar reacher seen from above (dm_control "reacher", as used by the study).

  Kinematics: shoulder at the origin, upper arm and forearm 0.12 m each (capsules of radius
  0.01 m, default density 1000 kg/m^3), a fingertip sphere and the end-effector site
  "fingertip" at the end of the forearm: reach 0.24 m.
  Limits (hinge ranges = the environment's state box): shoulder +-160 deg, elbow 0..160 deg
  (it bends one way only, so the two links never fold onto each other).
  Physics constants:
    joint damping b = 0.1 N m s/rad, motor gear g = 0.1 N m per unit of ctrl in [-1, 1]
      ->  terminal speed g/b = 1 rad/s, 0.5 rad (29 deg) per full-torque step of dt = 0.5 s;
    shoulder inertia about 1.3e-3 kg m^2 -> velocity time constant I/b ~ 0.013 s << dt, so
      motion is damping-dominated: each torque moves mostly its own joint.
  No gravity (the arm moves in the horizontal plane) and no contacts (contype = conaffinity
  = 0): the joint limits are the only constraints; they are soft, pushed against a limit a
  joint presses in by a fraction of a degree.
  Integration: timestep 0.01 s, the environment repeats each action 50 substeps (dt = 0.5 s;
  why: data_gen/reacher.py).
-->
<mujoco model="reacher2">
  <compiler angle="degree"/>
  <option timestep="0.01" gravity="0 0 0" integrator="implicitfast"/>

  <visual>
    <!-- Cheap software rendering: small shadow map, no multisampling. -->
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

    <body name="upper_arm" pos="0 0 0.02">
      <joint name="shoulder" range="-160 160"/>
      <geom name="upper_arm" type="capsule" fromto="0 0 0 0.12 0 0" size="0.01" material="arm"/>
      <body name="forearm" pos="0.12 0 0">
        <joint name="elbow" range="0 160"/>
        <geom name="forearm" type="capsule" fromto="0 0 0 0.12 0 0" size="0.01" material="arm"/>
        <geom name="finger" type="sphere" pos="0.12 0 0" size="0.014" material="finger"/>
        <site name="fingertip" pos="0.12 0 0" size="0.005" group="3"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="shoulder" joint="shoulder"/>
    <motor name="elbow" joint="elbow"/>
  </actuator>
</mujoco>
