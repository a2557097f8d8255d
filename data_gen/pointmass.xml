<!--
  Point mass in a bounded square, seen from above (Jaques et al. 2021, "pointmass").

  Physics constants (SI units), chosen so that one action of dt = 0.5 s is a small move:
    ball mass m = 0.1 kg, joint damping b = 1.0 N s/m  ->  velocity time constant m/b = 0.1 s
    motor gear g = 0.1 N per unit of ctrl in [-1, 1]    ->  terminal speed g/b = 0.1 m/s
    u = 1 held for 0.5 s from rest moves the ball 0.1 * (0.5 - 0.1 (1 - e^-5)) ~= 0.04 m
  The workspace is the square |x|, |y| <= 0.3 m (ball centre; slide-joint limits). The limits
  are soft constraints: pushed against a wall, the ball presses in by about 2 mm.
  Gravity acts along -z only; the slide joints keep the ball in the plane, so it has no
  effect on the planar motion. The ball has no contacts (contype = conaffinity = 0): it
  glides above the floor without friction; the joint limits are its only walls.
  Integration: timestep 0.02 s, the environment repeats each action 25 substeps (0.5 s).
-->
<mujoco model="pointmass">
  <option timestep="0.02" gravity="0 0 -9.81" integrator="implicitfast"/>

  <visual>
    <!-- Cheap software rendering: small shadow map, no multisampling. -->
    <quality shadowsize="0" offsamples="0"/>
    <global offwidth="64" offheight="64"/>
    <headlight ambient="0.3 0.3 0.3" diffuse="0.5 0.5 0.5" specular="0 0 0"/>
  </visual>

  <asset>
    <material name="floor" rgba="0.85 0.85 0.85 1" specular="0"/>
    <material name="border" rgba="0.15 0.15 0.2 1" specular="0"/>
    <material name="ball" rgba="0.9 0.15 0.1 1"/>
  </asset>

  <worldbody>
    <!-- Dark surround, then the light square the ball centre can reach plus its radius.
         Boxes, not planes: a plane is drawn as a fine grid, 3x slower in software GL. -->
    <geom name="surround" type="box" size="0.5 0.5 0.001" pos="0 0 -0.003" material="border"
          contype="0" conaffinity="0"/>
    <geom name="floor" type="box" size="0.34 0.34 0.001" pos="0 0 -0.001" material="floor"
          contype="0" conaffinity="0"/>
    <light name="light" pos="0 0 2" dir="0 0 -1" directional="true" castshadow="false"
           diffuse="0.2 0.2 0.2"/>
    <!-- Straight down, x to the right and y up in the image; frames |x|, |y| <= 0.36 m. -->
    <camera name="top" pos="0 0 0.9" xyaxes="1 0 0 0 1 0" fovy="45"/>

    <body name="ball" pos="0 0 0.04">
      <joint name="x" type="slide" axis="1 0 0" limited="true" range="-0.3 0.3" damping="1.0"/>
      <joint name="y" type="slide" axis="0 1 0" limited="true" range="-0.3 0.3" damping="1.0"/>
      <geom name="ball" type="sphere" size="0.04" mass="0.1" material="ball"
            contype="0" conaffinity="0"/>
    </body>
  </worldbody>

  <actuator>
    <motor name="fx" joint="x" gear="0.1" ctrlrange="-1 1" ctrllimited="true"/>
    <motor name="fy" joint="y" gear="0.1" ctrlrange="-1 1" ctrllimited="true"/>
  </actuator>
</mujoco>
