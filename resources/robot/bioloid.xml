<!--
  bioloid.xml: the thesis's customized Bioloid (34 cm, 18 AX-12+ servos) for MuJoCo 2.2.2.
  The same robot as resources/robot/bioloid.json: joint names, limits and the DH link lengths
  (mm) L1 = 33 sole-ankle, L2 = 15 knee offset, L3 = 74.9 thigh/shin, L4 = 17 hip axes-hip yaw,
  L5 = 29 hip yaw-pelvis, L6 = 50 hip lateral offset, L7 = 8 / L8 = 100 head (IMU) forward / up
  from the pelvis frame C. tests/sim/test_kinematics_vs_mujoco.cc cross-checks the two.
  At q = 0 the robot stands straight; world axes x forward, y left, z up.
  Joints are torque-driven (motor actuators, ±1.5 N·m): the AX-12+ servo model of the simulated
  backend computes the torque. Armature stands for the 254:1 gear's reflected inertia.
-->
<mujoco model="bioloid">
  <compiler angle="degree" autolimits="true"/>
  <option timestep="0.0025" integrator="Euler" gravity="0 0 -9.81"/>
  <size nconmax="100" njmax="300"/>

  <visual>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/>
    <global offwidth="1280" offheight="960"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.84 0.86" rgb2="0.72 0.74 0.76"
             width="256" height="256"/>
    <material name="floor" texture="grid" texrepeat="20 20"/>
    <material name="servo" rgba="0.15 0.15 0.17 1"/>
    <material name="frame" rgba="0.75 0.76 0.78 1"/>
    <material name="battery" rgba="0.2 0.35 0.6 1"/>
    <material name="sole" rgba="0.85 0.45 0.15 1"/>
  </asset>

  <default>
    <joint type="hinge" armature="0.003" damping="0.02" frictionloss="0.03"/>
    <!-- only soles, torso, head and arms collide (docs/sim.md, "MuJoCo notes") -->
    <geom contype="0" conaffinity="0" material="servo" density="0"/>
    <default class="body_collide">
      <geom contype="2" conaffinity="0" friction="0.8 0.02 0.01"/>
    </default>
    <default class="sole">
      <geom type="box" contype="1" conaffinity="1" condim="3" friction="1.0 0.02 0.01"
            material="sole"/>
    </default>
    <motor ctrllimited="true" ctrlrange="-1.5 1.5" gear="1"/>
    <site group="3" rgba="1 0.2 0.2 0.4"/>
  </default>

  <worldbody>
    <light name="sun" pos="0 0 2" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="5 5 0.1" contype="1" conaffinity="3" condim="3"
          friction="1.0 0.02 0.01" material="floor"/>

    <!-- pelvis frame C: L1 + 2 L3 + L4 + L5 = 228.8 mm above the ground when standing -->
    <body name="torso" pos="0 0 0.2288">
      <freejoint name="root"/>
      <!-- frame, electronics and batteries of the lighter torso, with the safety pads -->
      <geom name="torso" class="body_collide" type="box" pos="0 0 0.045" size="0.035 0.06 0.042"
            mass="0.42" material="battery"/>
      <geom name="pelvis" type="box" pos="0 0 0.0" size="0.03 0.07 0.008" mass="0.03"
            material="frame"/>
      <!-- head with the ADIS16360: the IMU frame is the thesis's head frame H (L7, L8) -->
      <geom name="head" class="body_collide" type="box" pos="0.008 0 0.105" size="0.022 0.028 0.02"
            mass="0.04" material="frame"/>
      <site name="imu" pos="0.008 0 0.100" size="0.006"/>

      <!-- left arm -->
      <body name="l_shoulder" pos="0 0.075 0.07">
        <joint name="l_shoulder_pitch" axis="0 1 0" range="-120 120"/>
        <geom type="box" pos="0 0.012 0" size="0.012 0.016 0.018" mass="0.06"/>
        <body name="l_upper_arm" pos="0 0.03 0">
          <joint name="l_shoulder_roll" axis="1 0 0" range="-90 90"/>
          <geom class="body_collide" type="capsule" fromto="0 0 0 0 0 -0.06" size="0.014"
                mass="0.06" material="servo"/>
          <body name="l_forearm" pos="0 0 -0.067">
            <joint name="l_elbow" axis="0 1 0" range="-120 120"/>
            <geom class="body_collide" type="capsule" fromto="0 0 0 0 0 -0.065" size="0.012"
                  mass="0.07" material="frame"/>
          </body>
        </body>
      </body>

      <!-- right arm -->
      <body name="r_shoulder" pos="0 -0.075 0.07">
        <joint name="r_shoulder_pitch" axis="0 1 0" range="-120 120"/>
        <geom type="box" pos="0 -0.012 0" size="0.012 0.016 0.018" mass="0.06"/>
        <body name="r_upper_arm" pos="0 -0.03 0">
          <joint name="r_shoulder_roll" axis="1 0 0" range="-90 90"/>
          <geom class="body_collide" type="capsule" fromto="0 0 0 0 0 -0.06" size="0.014"
                mass="0.06" material="servo"/>
          <body name="r_forearm" pos="0 0 -0.067">
            <joint name="r_elbow" axis="0 1 0" range="-120 120"/>
            <geom class="body_collide" type="capsule" fromto="0 0 0 0 0 -0.065" size="0.012"
                  mass="0.07" material="frame"/>
          </body>
        </body>
      </body>

      <!-- left leg: hip yaw L6 to the side and L5 below C -->
      <body name="l_hip_yaw_link" pos="0 0.05 -0.029">
        <joint name="l_hip_yaw" axis="0 0 1" range="-45 45"/>
        <geom type="box" pos="0 0 -0.004" size="0.016 0.018 0.01" mass="0.06"/>
        <body name="l_hip_roll_link" pos="0 0 -0.017">
          <joint name="l_hip_roll" axis="1 0 0" range="-45 45"/>
          <geom type="box" size="0.018 0.016 0.016" mass="0.065"/>
          <body name="l_thigh" pos="0 0 0">
            <joint name="l_hip_pitch" axis="0 1 0" range="-100 40"/>
            <geom type="capsule" fromto="0 0 -0.01 0.015 0 -0.0749" size="0.016" mass="0.085"
                  material="frame"/>
            <body name="l_shin" pos="0.015 0 -0.0749">
              <joint name="l_knee" axis="0 1 0" range="-5 130"/>
              <geom type="capsule" fromto="0 0 0 -0.015 0 -0.065" size="0.016" mass="0.075"/>
              <body name="l_ankle" pos="-0.015 0 -0.0749">
                <joint name="l_ankle_pitch" axis="0 1 0" range="-60 60"/>
                <geom type="box" size="0.016 0.018 0.014" mass="0.06"/>
                <body name="l_foot" pos="0 0 0">
                  <joint name="l_ankle_roll" axis="1 0 0" range="-40 40"/>
                  <geom type="box" pos="0 0 -0.016" size="0.02 0.016 0.01" mass="0.02"/>
                  <geom name="l_sole" class="sole" pos="0 0 -0.029" size="0.05 0.03 0.004"
                        mass="0.04"/>
                  <site name="l_sole" pos="0 0 -0.033" size="0.004"/>
                  <site name="l_touch" type="box" pos="0 0 -0.031" size="0.052 0.032 0.006"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <!-- right leg: the mirror image -->
      <body name="r_hip_yaw_link" pos="0 -0.05 -0.029">
        <joint name="r_hip_yaw" axis="0 0 1" range="-45 45"/>
        <geom type="box" pos="0 0 -0.004" size="0.016 0.018 0.01" mass="0.06"/>
        <body name="r_hip_roll_link" pos="0 0 -0.017">
          <joint name="r_hip_roll" axis="1 0 0" range="-45 45"/>
          <geom type="box" size="0.018 0.016 0.016" mass="0.065"/>
          <body name="r_thigh" pos="0 0 0">
            <joint name="r_hip_pitch" axis="0 1 0" range="-100 40"/>
            <geom type="capsule" fromto="0 0 -0.01 0.015 0 -0.0749" size="0.016" mass="0.085"
                  material="frame"/>
            <body name="r_shin" pos="0.015 0 -0.0749">
              <joint name="r_knee" axis="0 1 0" range="-5 130"/>
              <geom type="capsule" fromto="0 0 0 -0.015 0 -0.065" size="0.016" mass="0.075"/>
              <body name="r_ankle" pos="-0.015 0 -0.0749">
                <joint name="r_ankle_pitch" axis="0 1 0" range="-60 60"/>
                <geom type="box" size="0.016 0.018 0.014" mass="0.06"/>
                <body name="r_foot" pos="0 0 0">
                  <joint name="r_ankle_roll" axis="1 0 0" range="-40 40"/>
                  <geom type="box" pos="0 0 -0.016" size="0.02 0.016 0.01" mass="0.02"/>
                  <geom name="r_sole" class="sole" pos="0 0 -0.029" size="0.05 0.03 0.004"
                        mass="0.04"/>
                  <site name="r_sole" pos="0 0 -0.033" size="0.004"/>
                  <site name="r_touch" type="box" pos="0 0 -0.031" size="0.052 0.032 0.006"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="l_shoulder_pitch" joint="l_shoulder_pitch"/>
    <motor name="r_shoulder_pitch" joint="r_shoulder_pitch"/>
    <motor name="l_shoulder_roll" joint="l_shoulder_roll"/>
    <motor name="r_shoulder_roll" joint="r_shoulder_roll"/>
    <motor name="l_elbow" joint="l_elbow"/>
    <motor name="r_elbow" joint="r_elbow"/>
    <motor name="l_hip_yaw" joint="l_hip_yaw"/>
    <motor name="r_hip_yaw" joint="r_hip_yaw"/>
    <motor name="l_hip_roll" joint="l_hip_roll"/>
    <motor name="r_hip_roll" joint="r_hip_roll"/>
    <motor name="l_hip_pitch" joint="l_hip_pitch"/>
    <motor name="r_hip_pitch" joint="r_hip_pitch"/>
    <motor name="l_knee" joint="l_knee"/>
    <motor name="r_knee" joint="r_knee"/>
    <motor name="l_ankle_pitch" joint="l_ankle_pitch"/>
    <motor name="r_ankle_pitch" joint="r_ankle_pitch"/>
    <motor name="l_ankle_roll" joint="l_ankle_roll"/>
    <motor name="r_ankle_roll" joint="r_ankle_roll"/>
  </actuator>

  <sensor>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_accel" site="imu"/>
    <touch name="l_touch" site="l_touch"/>
    <touch name="r_touch" site="r_touch"/>
  </sensor>
</mujoco>
