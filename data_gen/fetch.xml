<!--
  A fetch-like arm driven in end-effector coordinates (the study used OpenAI Gym's Fetch,
  whose end effector follows a mocap target; here the simulator does the inverse kinematics
  through Cartesian actuators instead, so that every action is an actuator control).

  Kinematics: shoulder at (0, 0, 0.5) with a base yaw joint (about z) and a shoulder pitch
  joint, upper arm and forearm 0.4 m, an elbow pitch joint, then a wrist pitch joint and a
  gripper hanging 0.12 m below the wrist with two fingers on slide joints. The site "grip",
  between the fingertips, is the end effector. Pitch joints turn about -y, so positive angles
  lift; at zero angles the arm points along +x. A fixed tendon equality holds
  shoulder + elbow + wrist = 0, which keeps the gripper pointing straight down; a joint
  equality makes the right finger mirror the left.
  Actuation (all "velocity" servos, force = kv (ctrl - gear * velocity)): three act on the
  site "grip" along the world axes (site transmission with refsite "origin": MuJoCo maps the
  Cartesian force to joint torques through the site Jacobian, the inverse kinematics "in the
  simulator"); gear 4 gives a commanded speed of 0.25 m/s per unit of ctrl, 2.5 cm per
  full action of dt = 0.1 s. The fourth drives the left finger, gear 10: 0.1 m/s of finger
  travel, so the opening (twice the finger travel, 0 .. 0.16 m) changes by 2 cm per full
  action. The fingers are red boxes 7 cm long under a 20 cm palm, large enough to be seen
  opening at 64 x 64 pixels.
  No gravity (the study's fetch was not subject to it) and no contacts.
  Integration: timestep 0.005 s, the environment repeats each action 20 substeps (0.1 s) and
  scales it down near the faces of the workspace box so the end effector stays inside.
  Camera "front": from (1.25, -0.85, 0.95), the front right and above, looking at
  (0.35, 0, 0.4) so the whole arm stays in view and the gripper is as large as it can be; the
  image's horizontal axis runs mostly along world y, the fingers' axis at yaw 0; the table top
  under the workspace gives a depth cue.
-->
<mujoco model="fetch">
  <compiler angle="radian"/>
  <option timestep="0.005" gravity="0 0 0" integrator="implicitfast"/>

  <visual>
    <quality shadowsize="0" offsamples="0"/>
    <global offwidth="64" offheight="64"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5" specular="0 0 0"/>
  </visual>

  <default>
    <joint type="hinge" axis="0 -1 0" limited="true" damping="0.5" armature="0.01"/>
    <geom contype="0" conaffinity="0" material="arm"/>
  </default>

  <asset>
    <material name="floor" rgba="0.55 0.55 0.6 1" specular="0"/>
    <material name="table" rgba="0.75 0.6 0.45 1" specular="0"/>
    <material name="arm" rgba="0.9 0.9 0.9 1" specular="0.1"/>
    <material name="joint" rgba="0.2 0.3 0.6 1" specular="0"/>
    <material name="gripper" rgba="0.15 0.15 0.15 1" specular="0"/>
    <material name="finger" rgba="0.85 0.2 0.15 1" specular="0"/>
  </asset>

  <worldbody>
    <light name="light" pos="1 -1 2" dir="-0.4 0.4 -1" directional="true" castshadow="false"
           diffuse="0.4 0.4 0.4"/>
    <camera name="front" pos="1.25 -0.85 0.95" xyaxes="0.6866 0.7270 0 -0.2952 0.2788 0.9139"
            fovy="45"/>
    <site name="origin" pos="0 0 0" size="0.01" group="3"/>
    <!-- Boxes, not planes: a plane is drawn as a fine grid, 3x slower in software GL. -->
    <geom name="floor" type="box" size="3 3 0.005" pos="0 0 -0.005" material="floor"/>
    <geom name="table" type="box" size="0.3 0.35 0.025" pos="0.5 0 0.025" material="table"/>
    <geom name="pedestal" type="cylinder" size="0.08 0.25" pos="0 0 0.25" material="joint"/>

    <body name="turret" pos="0 0 0.5">
      <joint name="yaw" axis="0 0 1" range="-1.5 1.5"/>
      <geom name="turret" type="cylinder" size="0.06 0.05" material="joint"/>
      <body name="upper_arm">
        <joint name="shoulder" range="-0.5 1.5"/>
        <geom name="upper_arm" type="capsule" fromto="0 0 0 0.4 0 0" size="0.035"/>
        <body name="forearm" pos="0.4 0 0">
          <joint name="elbow" range="-3.0 -0.05"/>
          <geom name="elbow" type="cylinder" size="0.04 0.04" euler="1.5708 0 0"
                material="joint"/>
          <geom name="forearm" type="capsule" fromto="0 0 0 0.4 0 0" size="0.03"/>
          <body name="gripper" pos="0.4 0 0">
            <joint name="wrist" range="-2.0 3.2"/>
            <geom name="wrist" type="capsule" fromto="0 0 0 0 0 -0.07" size="0.025"
                  material="gripper"/>
            <geom name="palm" type="box" size="0.02 0.1 0.01" pos="0 0 -0.08"
                  material="gripper"/>
            <site name="grip" pos="0 0 -0.12" size="0.01" group="3"/>
            <body name="left_finger" pos="0 0 -0.115">
              <joint name="left_finger" type="slide" axis="0 1 0" range="0 0.08"
                     damping="1.0"/>
              <geom name="left_finger" type="box" size="0.015 0.01 0.035" pos="0 0.01 0"
                    material="finger"/>
            </body>
            <body name="right_finger" pos="0 0 -0.115">
              <joint name="right_finger" type="slide" axis="0 -1 0" range="0 0.08"
                     damping="1.0"/>
              <geom name="right_finger" type="box" size="0.015 0.01 0.035" pos="0 -0.01 0"
                    material="finger"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <fixed name="level">
      <joint joint="shoulder" coef="1"/>
      <joint joint="elbow" coef="1"/>
      <joint joint="wrist" coef="1"/>
    </fixed>
  </tendon>

  <equality>
    <tendon name="level" tendon1="level" polycoef="0 0 0 0 0"/>
    <joint name="fingers" joint1="right_finger" joint2="left_finger" polycoef="0 1 0 0 0"/>
  </equality>

  <actuator>
    <velocity name="x" site="grip" refsite="origin" gear="4 0 0 0 0 0" kv="15"
              ctrlrange="-1 1" ctrllimited="true"/>
    <velocity name="y" site="grip" refsite="origin" gear="0 4 0 0 0 0" kv="15"
              ctrlrange="-1 1" ctrllimited="true"/>
    <velocity name="z" site="grip" refsite="origin" gear="0 0 4 0 0 0" kv="15"
              ctrlrange="-1 1" ctrllimited="true"/>
    <velocity name="grip" joint="left_finger" gear="10" kv="2" ctrlrange="-1 1"
              ctrllimited="true"/>
  </actuator>
</mujoco>
