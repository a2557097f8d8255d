<!--
  Franka Emika Panda, 7 joints, as capsules with the real kinematics (no meshes: meshes are
  slow to render in software GL, and capsules keep the silhouette that matters at 64x64).

  Kinematics: Franka's published modified (Craig) Denavit-Hartenberg parameters,
      joint   a (m)     d (m)   alpha
        1     0         0.333    0
        2     0         0       -pi/2
        3     0         0.316    pi/2
        4     0.0825    0        pi/2
        5    -0.0825    0.384   -pi/2
        6     0         0        pi/2
        7     0.088     0        pi/2
      flange  0         0.107    0
  Body i sits at pos = (a, 0, 0) + RotX(alpha) (0, 0, d) in its parent with quat = RotX(alpha)
  and turns about its local z (the same frames as MuJoCo Menagerie's panda). The hand is
  mounted on the flange turned by -45 deg about z; the end-effector site "tcp" is the
  centre between the fingertips, 0.1034 m past the flange. Fingers are fixed (no gripper).
  Real joint limits (rad): q1, q3, q5, q7 +-2.8973; q2 +-1.7628; q4 -3.0718..-0.0698;
  q6 -0.0175..3.7525. Zero angles = the arm straight up.
  Geometry: one capsule along every non-zero link offset, a dark cylinder at every joint
  along its axis, a box hand with two fingers; light grey arm on the default black
  background. There is no floor: without contacts the arm can pass below its base within the
  real limits, and a floor would hide it from the camera.
  Physics: no gravity (as if gravity-compensated) and no contacts; every joint has damping
  b = 200 N m s/rad and a torque motor of gear 300 N m per unit of ctrl in [-1, 1]: terminal
  speed 1.5 rad/s (the real arm's limits are 2.2-2.6 rad/s), 2.5-4 deg in 0.05 s from rest
  (the shoulder, moving the most inertia, is the slowest). Integration: timestep 0.005 s, 50
  substeps per action (dt = 0.25 s; why: data_gen/panda.py).
  Camera "side": horizontal, looking along +y from 2.54 m, orthogonal to the x-z plane the
  arm moves in at q1 = q3 = 0; it frames |x| <= 1.05 m and z = 0.45 +- 1.05 m at y = 0: the
  whole workspace within the joint limits (the hand reaches |x| <= 0.93 m, z -0.32..1.27 m).
-->
<mujoco model="panda">
  <compiler angle="radian"/>
  <option timestep="0.005" gravity="0 0 0" integrator="implicitfast"/>

  <visual>
    <quality shadowsize="0" offsamples="0"/>
    <global offwidth="64" offheight="64"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5" specular="0 0 0"/>
  </visual>

  <default>
    <joint type="hinge" axis="0 0 1" limited="true" damping="200" armature="0.1"/>
    <geom contype="0" conaffinity="0" material="link"/>
    <motor gear="300" ctrlrange="-1 1" ctrllimited="true"/>
    <default class="housing">
      <geom type="cylinder" size="0.065 0.065" material="joint"/>
    </default>
  </default>

  <asset>
    <material name="link" rgba="0.92 0.92 0.92 1" specular="0.1"/>
    <material name="joint" rgba="0.25 0.25 0.28 1" specular="0"/>
    <material name="hand" rgba="0.15 0.15 0.15 1" specular="0"/>
    <material name="base" rgba="0.4 0.4 0.45 1" specular="0"/>
  </asset>

  <worldbody>
    <light name="light" pos="0 -2 2" dir="0 1 -1" directional="true" castshadow="false"
           diffuse="0.4 0.4 0.4"/>
    <camera name="side" pos="0 -2.54 0.45" xyaxes="1 0 0 0 0 1" fovy="45"/>
    <geom name="plinth" type="cylinder" size="0.12 0.02" pos="0 0 0.02" material="base"/>

    <body name="link0">
      <geom name="link0" type="capsule" fromto="0 0 0.04 0 0 0.14" size="0.07"/>
      <body name="link1" pos="0 0 0.333">
        <joint name="joint1" range="-2.8973 2.8973"/>
        <geom name="link1" type="capsule" fromto="0 0 -0.18 0 0 0" size="0.06"/>
        <body name="link2" quat="1 -1 0 0">
          <joint name="joint2" range="-1.7628 1.7628"/>
          <geom name="joint2" class="housing"/>
          <geom name="link2" type="capsule" fromto="0 0 0 0 -0.316 0" size="0.06"/>
          <body name="link3" pos="0 -0.316 0" quat="1 1 0 0">
            <joint name="joint3" range="-2.8973 2.8973"/>
            <geom name="link3" type="capsule" fromto="0 0 0 0.0825 0 0" size="0.055"/>
            <body name="link4" pos="0.0825 0 0" quat="1 1 0 0">
              <joint name="joint4" range="-3.0718 -0.0698"/>
              <geom name="joint4" class="housing"/>
              <geom name="link4" type="capsule" fromto="0 0 0 -0.0825 0.384 0" size="0.05"/>
              <body name="link5" pos="-0.0825 0.384 0" quat="1 -1 0 0">
                <joint name="joint5" range="-2.8973 2.8973"/>
                <geom name="link5" type="capsule" fromto="0 0 -0.2 0 0 -0.02" size="0.05"/>
                <body name="link6" quat="1 1 0 0">
                  <joint name="joint6" range="-0.0175 3.7525"/>
                  <geom name="joint6" class="housing" size="0.05 0.05"/>
                  <geom name="link6" type="capsule" fromto="0 0 0 0.088 0 0" size="0.045"/>
                  <body name="link7" pos="0.088 0 0" quat="1 1 0 0">
                    <joint name="joint7" range="-2.8973 2.8973"/>
                    <geom name="link7" type="capsule" fromto="0 0 0 0 0 0.107" size="0.04"/>
                    <body name="hand" pos="0 0 0.107" euler="0 0 -0.785398163">
                      <geom name="palm" type="box" size="0.025 0.1 0.03" pos="0 0 0.03"
                            material="hand"/>
                      <geom name="left_finger" type="box" size="0.01 0.01 0.025"
                            pos="0 0.04 0.085" material="hand"/>
                      <geom name="right_finger" type="box" size="0.01 0.01 0.025"
                            pos="0 -0.04 0.085" material="hand"/>
                      <site name="tcp" pos="0 0 0.1034" size="0.01" group="3"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="joint1" joint="joint1"/>
    <motor name="joint2" joint="joint2"/>
    <motor name="joint3" joint="joint3"/>
    <motor name="joint4" joint="joint4"/>
    <motor name="joint5" joint="joint5"/>
    <motor name="joint6" joint="joint6"/>
    <motor name="joint7" joint="joint7"/>
  </actuator>
</mujoco>
