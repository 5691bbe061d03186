<!--
  cpwalk reference biped: a floating-base biped with 6 position-servoed joints per leg,
  loosely modelled on the DLR Biped (total mass 50.2 kg). Documented in cpmodel/biped.py.

  Frames: world x forward, y left, z up. Every joint frame is aligned with the world frame in
  the zero pose (legs straight down). Leg chain per side (S = l / r, y = +-0.10 m):
    torso (free joint, origin = hip centre line)
      -> S_hip_yaw (z) -> S_hip_roll (x) -> S_hip_pitch (y)   [all at (0, +-0.10, 0)]
      -> thigh 0.44 m -> S_knee (y) -> shank 0.44 m
      -> S_ankle_pitch (y) -> S_ankle_roll (x)                  [ankle centre]
      -> foot: sole 0.22 x 0.12 m, 0.08 m below the ankle, sole centre under the ankle.
  Joints: armature 0.5 kg m^2 (reflected motor inertia), damping 0.5 N m s/rad.
  The 6-axis force-torque sensor sits at the ankle centre in the foot body (site S_ft), i.e.
  between the ankle roll joint and the foot; the site S_sole marks the sole centre.
  Only the feet collide (with the floor); the rest of the robot has contype = conaffinity = 0.
-->
<mujoco model="cpwalk_biped">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0005" integrator="implicitfast" gravity="0 0 -9.81" cone="pyramidal">
    <flag energy="disable"/>
  </option>
  <size memory="2M"/>

  <default>
    <joint damping="0.5" armature="0.5" limited="true"/>
    <geom contype="0" conaffinity="0" density="0" material="link"/>
    <site size="0.01" rgba="1 0.2 0.2 1"/>
    <default class="sole">
      <geom type="box" contype="1" conaffinity="1" condim="3" friction="1.0 0.005 0.0001"
            solref="0.01 1" solimp="0.95 0.99 0.001" material="sole"/>
    </default>
  </default>

  <visual>
    <global offwidth="1280" offheight="960"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.7 0.9" rgb2="0.95 0.97 1"
             width="256" height="256"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.84 0.86" rgb2="0.7 0.72 0.74"
             width="512" height="512"/>
    <material name="grid" texture="grid" texrepeat="10 10" texuniform="true"/>
    <material name="torso" rgba="0.25 0.45 0.75 1"/>
    <material name="link" rgba="0.7 0.7 0.75 1"/>
    <material name="sole" rgba="0.2 0.2 0.25 1"/>
    <material name="left" rgba="0.85 0.55 0.25 1"/>
    <material name="right" rgba="0.35 0.7 0.4 1"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 -2 4" dir="0 0.4 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="1" conaffinity="1"
          condim="3" friction="1.0 0.005 0.0001"/>
    <camera name="side" mode="fixed" pos="0.25 -2.8 0.75" xyaxes="1 0 0 0 0 1"/>
    <camera name="front_oblique" mode="fixed" pos="2.2 -1.8 1.2" xyaxes="0.678 0.735 0 -0.162 0.150 0.976"/>

    <body name="torso" pos="0 0 0.848">
      <freejoint name="root"/>
      <inertial pos="0 0 0.20" mass="27.0" diaginertia="0.5625 0.45 0.2925"/>
      <geom name="torso_box" type="box" size="0.10 0.15 0.20" pos="0 0 0.20" material="torso"/>
      <geom name="pelvis" type="capsule" fromto="0 -0.12 0 0 0.12 0" size="0.05" material="torso"/>
      <site name="imu" pos="0 0 0.20"/>

      <!-- ============================== left leg ============================== -->
      <body name="l_hip_yaw_link" pos="0 0.10 0">
        <joint name="l_hip_yaw" axis="0 0 1" range="-0.6 0.6"/>
        <inertial pos="0 0 0" mass="0.8" diaginertia="0.001 0.001 0.001"/>
        <body name="l_hip_roll_link">
          <joint name="l_hip_roll" axis="1 0 0" range="-0.5 0.5"/>
          <inertial pos="0 0 0" mass="0.8" diaginertia="0.001 0.001 0.001"/>
          <geom type="sphere" size="0.055" material="left"/>
          <body name="l_thigh">
            <joint name="l_hip_pitch" axis="0 1 0" range="-1.6 0.7"/>
            <inertial pos="0 0 -0.19" mass="5.0" diaginertia="0.0832 0.0832 0.00625"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.44" size="0.045" material="left"/>
            <body name="l_shank" pos="0 0 -0.44">
              <joint name="l_knee" axis="0 1 0" range="0.0 2.3"/>
              <inertial pos="0 0 -0.18" mass="3.0" diaginertia="0.0495 0.0495 0.0024"/>
              <geom type="capsule" fromto="0 0 0 0 0 -0.44" size="0.038" material="left"/>
              <body name="l_ankle_link" pos="0 0 -0.44">
                <joint name="l_ankle_pitch" axis="0 1 0" range="-1.2 1.2"/>
                <inertial pos="0 0 0" mass="0.5" diaginertia="0.0005 0.0005 0.0005"/>
                <body name="l_foot">
                  <joint name="l_ankle_roll" axis="1 0 0" range="-0.6 0.6"/>
                  <inertial pos="0 0 -0.06" mass="1.5" diaginertia="0.0019 0.0062 0.00785"/>
                  <geom type="cylinder" fromto="0 0 0 0 0 -0.05" size="0.03" material="left"/>
                  <geom name="l_sole" class="sole" size="0.11 0.06 0.015" pos="0 0 -0.065"/>
                  <site name="l_ft" pos="0 0 0"/>
                  <site name="l_sole" pos="0 0 -0.08"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <!-- ============================== right leg ============================= -->
      <body name="r_hip_yaw_link" pos="0 -0.10 0">
        <joint name="r_hip_yaw" axis="0 0 1" range="-0.6 0.6"/>
        <inertial pos="0 0 0" mass="0.8" diaginertia="0.001 0.001 0.001"/>
        <body name="r_hip_roll_link">
          <joint name="r_hip_roll" axis="1 0 0" range="-0.5 0.5"/>
          <inertial pos="0 0 0" mass="0.8" diaginertia="0.001 0.001 0.001"/>
          <geom type="sphere" size="0.055" material="right"/>
          <body name="r_thigh">
            <joint name="r_hip_pitch" axis="0 1 0" range="-1.6 0.7"/>
            <inertial pos="0 0 -0.19" mass="5.0" diaginertia="0.0832 0.0832 0.00625"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.44" size="0.045" material="right"/>
            <body name="r_shank" pos="0 0 -0.44">
              <joint name="r_knee" axis="0 1 0" range="0.0 2.3"/>
              <inertial pos="0 0 -0.18" mass="3.0" diaginertia="0.0495 0.0495 0.0024"/>
              <geom type="capsule" fromto="0 0 0 0 0 -0.44" size="0.038" material="right"/>
              <body name="r_ankle_link" pos="0 0 -0.44">
                <joint name="r_ankle_pitch" axis="0 1 0" range="-1.2 1.2"/>
                <inertial pos="0 0 0" mass="0.5" diaginertia="0.0005 0.0005 0.0005"/>
                <body name="r_foot">
                  <joint name="r_ankle_roll" axis="1 0 0" range="-0.6 0.6"/>
                  <inertial pos="0 0 -0.06" mass="1.5" diaginertia="0.0019 0.0062 0.00785"/>
                  <geom type="cylinder" fromto="0 0 0 0 0 -0.05" size="0.03" material="right"/>
                  <geom name="r_sole" class="sole" size="0.11 0.06 0.015" pos="0 0 -0.065"/>
                  <site name="r_ft" pos="0 0 0"/>
                  <site name="r_sole" pos="0 0 -0.08"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- Stiff position servos (PD), torque-limited: tau = clamp(kp (ctrl - q) - kv qdot, +-limit).
       cpmodel.biped sends ctrl = q_des + (kv / kp) qdot_des, so that
       tau = kp (q_des - q) + kv (qdot_des - qdot). -->
  <actuator>
    <position name="l_hip_yaw" joint="l_hip_yaw" kp="30000" kv="1200" forcerange="-120 120" ctrllimited="false"/>
    <position name="l_hip_roll" joint="l_hip_roll" kp="100000" kv="4000" forcerange="-250 250" ctrllimited="false"/>
    <position name="l_hip_pitch" joint="l_hip_pitch" kp="100000" kv="4000" forcerange="-250 250" ctrllimited="false"/>
    <position name="l_knee" joint="l_knee" kp="100000" kv="4000" forcerange="-300 300" ctrllimited="false"/>
    <position name="l_ankle_pitch" joint="l_ankle_pitch" kp="100000" kv="4000" forcerange="-200 200" ctrllimited="false"/>
    <position name="l_ankle_roll" joint="l_ankle_roll" kp="100000" kv="4000" forcerange="-150 150" ctrllimited="false"/>
    <position name="r_hip_yaw" joint="r_hip_yaw" kp="30000" kv="1200" forcerange="-120 120" ctrllimited="false"/>
    <position name="r_hip_roll" joint="r_hip_roll" kp="100000" kv="4000" forcerange="-250 250" ctrllimited="false"/>
    <position name="r_hip_pitch" joint="r_hip_pitch" kp="100000" kv="4000" forcerange="-250 250" ctrllimited="false"/>
    <position name="r_knee" joint="r_knee" kp="100000" kv="4000" forcerange="-300 300" ctrllimited="false"/>
    <position name="r_ankle_pitch" joint="r_ankle_pitch" kp="100000" kv="4000" forcerange="-200 200" ctrllimited="false"/>
    <position name="r_ankle_roll" joint="r_ankle_roll" kp="100000" kv="4000" forcerange="-150 150" ctrllimited="false"/>
  </actuator>

  <sensor>
    <force name="l_ft_force" site="l_ft"/>
    <torque name="l_ft_torque" site="l_ft"/>
    <force name="r_ft_force" site="r_ft"/>
    <torque name="r_ft_torque" site="r_ft"/>
  </sensor>
</mujoco>
