<!-- Heron: a 23 kg test biped for Chekhov, written from scratch (MIT, this project's own),
     to try a robot that is neither the home biped (biped.xml) nor the Booster T1 in any
     way a real robot may differ:
       - its hips turn roll, yaw, pitch (hip to ankle), some axes negative (the hip and
         knee pitches about -y, the right leg's roll and yaw mirrored), ranges asymmetric;
       - the base is a light pelvis (the free joint); the heavy torso sits above it on a
         three-joint waist (yaw, roll, pitch); arms of four joints;
       - feet touched by four capsules each (a frame around the sole), the sole's centre
         2 cm ahead of the ankle; the robot's geoms collide on contype bit 2;
       - inertias given explicitly on some bodies, from the geoms on others;
       - actuators of every kind: position servos with forcerange (gear 2 on the hip
         pitches), motors with gear and ctrlrange (knees, ankle pitches), and torque limits
         only as a joint's actuatorfrcrange with no actuator (ankle rolls, arms);
       - a keyframe named "ready" (knees bent 0.7 rad).
     Frames: x forward, y left, z up. Lengths: hip roll axis to sole 0.76 m straight;
     thigh 0.32 m, shank 0.30 m. -->
<mujoco model="heron">
  <compiler angle="radian" autolimits="true"/>
  <option integrator="implicitfast" timestep="0.002"/>

  <default>
    <joint damping="0.3" armature="0.01"/>
    <geom contype="2" conaffinity="1" condim="3" friction="0.9 0.005 0.0001" rgba="0.35 0.55 0.45 1"/>
    <default class="toe">
      <geom type="capsule" size="0.015" rgba="0.15 0.15 0.15 1"/>
    </default>
    <default class="look">
      <geom contype="0" conaffinity="0" mass="0" group="2" rgba="0.8 0.8 0.75 1"/>
    </default>
  </default>

  <worldbody>
    <light name="top" pos="0 0 3" dir="0 0 -1" directional="true"/>
    <body name="pelvis" pos="0 0 0.78">
      <freejoint name="floating"/>
      <inertial pos="0 0 0.01" mass="3.0" diaginertia="0.012 0.008 0.011"/>
      <geom name="pelvis_hull" type="capsule" fromto="0 -0.075 0 0 0.075 0" size="0.055"/>

      <body name="waist_yaw_link" pos="0 0 0.07">
        <joint name="waist_yaw" axis="0 0 1" range="-1.0 0.8"/>
        <geom type="cylinder" size="0.05 0.015" mass="0.3"/>
        <body name="waist_roll_link" pos="0 0 0.03">
          <joint name="waist_roll" axis="-1 0 0" range="-0.4 0.5"/>
          <geom type="sphere" size="0.035" mass="0.3"/>
          <body name="chest" pos="0 0 0.02">
            <joint name="waist_pitch" axis="0 1 0" range="-0.3 0.9"/>
            <inertial pos="0.012 0 0.17" mass="6.0" fullinertia="0.075 0.060 0.032 0 0.002 0"/>
            <geom name="chest_box" type="box" size="0.065 0.1 0.12" pos="0 0 0.15"/>
            <geom name="head" type="sphere" size="0.075" pos="0.01 0 0.36"/>
            <body name="left_shoulder" pos="0 0.135 0.24">
              <joint name="left_shoulder_pitch" axis="0 1 0" range="-2.5 1.0" actuatorfrcrange="-15 15"/>
              <geom type="sphere" size="0.03" mass="0.2"/>
              <body name="left_upper_arm_root" pos="0 0.03 0">
                <joint name="left_shoulder_roll" axis="1 0 0" range="-0.2 1.6" actuatorfrcrange="-15 15"/>
                <geom type="sphere" size="0.025" mass="0.1"/>
                <body name="left_upper_arm" pos="0 0 0">
                  <joint name="left_shoulder_yaw" axis="0 0 1" range="-1.2 1.2" actuatorfrcrange="-8 8"/>
                  <geom type="capsule" fromto="0 0 0 0 0 -0.19" size="0.028" mass="0.5"/>
                  <body name="left_forearm" pos="0 0 -0.19">
                    <joint name="left_elbow" axis="0 -1 0" range="-0.1 2.0" actuatorfrcrange="-10 10"/>
                    <geom type="capsule" fromto="0 0 0 0.17 0 0" size="0.025" mass="0.4"/>
                  </body>
                </body>
              </body>
            </body>
            <body name="right_shoulder" pos="0 -0.135 0.24">
              <joint name="right_shoulder_pitch" axis="0 1 0" range="-2.5 1.0" actuatorfrcrange="-15 15"/>
              <geom type="sphere" size="0.03" mass="0.2"/>
              <body name="right_upper_arm_root" pos="0 -0.03 0">
                <joint name="right_shoulder_roll" axis="-1 0 0" range="-0.2 1.6" actuatorfrcrange="-15 15"/>
                <geom type="sphere" size="0.025" mass="0.1"/>
                <body name="right_upper_arm" pos="0 0 0">
                  <joint name="right_shoulder_yaw" axis="0 0 -1" range="-1.2 1.2" actuatorfrcrange="-8 8"/>
                  <geom type="capsule" fromto="0 0 0 0 0 -0.19" size="0.028" mass="0.5"/>
                  <body name="right_forearm" pos="0 0 -0.19">
                    <joint name="right_elbow" axis="0 -1 0" range="-0.1 2.0" actuatorfrcrange="-10 10"/>
                    <geom type="capsule" fromto="0 0 0 0.17 0 0" size="0.025" mass="0.4"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <body name="left_hip_roll_link" pos="0 0.085 -0.03">
        <joint name="left_hip_roll" axis="1 0 0" range="-0.35 0.6"/>
        <geom type="cylinder" size="0.04 0.03" quat="0.7071 0 0.7071 0" mass="0.7"/>
        <body name="left_hip_yaw_link" pos="0 0 -0.05">
          <joint name="left_hip_yaw" axis="0 0 1" range="-0.5 0.9"/>
          <geom type="cylinder" size="0.04 0.02" mass="0.6"/>
          <body name="left_thigh" pos="0 0 -0.05">
            <joint name="left_hip_pitch" axis="0 -1 0" range="-0.6 2.2"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.32" size="0.045" mass="2.0"/>
            <body name="left_shin" pos="0 0 -0.32">
              <joint name="left_knee" axis="0 -1 0" range="-2.3 0.02"/>
              <geom type="capsule" fromto="0 0 0 0 0 -0.27" size="0.035" mass="1.3"/>
              <body name="left_ankle_link" pos="0 0 -0.30">
                <joint name="left_ankle_pitch" axis="0 1 0" range="-0.9 0.6"/>
                <inertial pos="0 0 0" mass="0.1" diaginertia="0.0001 0.0001 0.0001"/>
                <body name="left_sole_frame" pos="0 0 0">
                  <joint name="left_ankle_roll" axis="1 0 0" range="-0.3 0.4" actuatorfrcrange="-25 25"/>
                  <inertial pos="0.02 0 -0.03" mass="0.6" diaginertia="0.0006 0.0018 0.0021"/>
                  <geom class="toe" fromto="-0.075 0.045 -0.035 0.115 0.045 -0.035"/>
                  <geom class="toe" fromto="-0.075 -0.045 -0.035 0.115 -0.045 -0.035"/>
                  <geom class="toe" fromto="0.115 0.045 -0.035 0.115 -0.045 -0.035"/>
                  <geom class="toe" fromto="-0.075 0.045 -0.035 -0.075 -0.045 -0.035"/>
                  <geom class="look" type="box" size="0.095 0.045 0.012" pos="0.02 0 -0.025"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <body name="right_hip_roll_link" pos="0 -0.085 -0.03">
        <joint name="right_hip_roll" axis="-1 0 0" range="-0.35 0.6"/>
        <geom type="cylinder" size="0.04 0.03" quat="0.7071 0 0.7071 0" mass="0.7"/>
        <body name="right_hip_yaw_link" pos="0 0 -0.05">
          <joint name="right_hip_yaw" axis="0 0 -1" range="-0.5 0.9"/>
          <geom type="cylinder" size="0.04 0.02" mass="0.6"/>
          <body name="right_thigh" pos="0 0 -0.05">
            <joint name="right_hip_pitch" axis="0 -1 0" range="-0.6 2.2"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.32" size="0.045" mass="2.0"/>
            <body name="right_shin" pos="0 0 -0.32">
              <joint name="right_knee" axis="0 -1 0" range="-2.3 0.02"/>
              <geom type="capsule" fromto="0 0 0 0 0 -0.27" size="0.035" mass="1.3"/>
              <body name="right_ankle_link" pos="0 0 -0.30">
                <joint name="right_ankle_pitch" axis="0 1 0" range="-0.9 0.6"/>
                <inertial pos="0 0 0" mass="0.1" diaginertia="0.0001 0.0001 0.0001"/>
                <body name="right_sole_frame" pos="0 0 0">
                  <joint name="right_ankle_roll" axis="-1 0 0" range="-0.3 0.4" actuatorfrcrange="-25 25"/>
                  <inertial pos="0.02 0 -0.03" mass="0.6" diaginertia="0.0006 0.0018 0.0021"/>
                  <geom class="toe" fromto="-0.075 0.045 -0.035 0.115 0.045 -0.035"/>
                  <geom class="toe" fromto="-0.075 -0.045 -0.035 0.115 -0.045 -0.035"/>
                  <geom class="toe" fromto="0.115 0.045 -0.035 0.115 -0.045 -0.035"/>
                  <geom class="toe" fromto="-0.075 0.045 -0.035 -0.075 -0.045 -0.035"/>
                  <geom class="look" type="box" size="0.095 0.045 0.012" pos="0.02 0 -0.025"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="waist_yaw_servo" joint="waist_yaw" kp="150" forcerange="-30 30"/>
    <position name="waist_roll_servo" joint="waist_roll" kp="300" forcerange="-40 40"/>
    <position name="waist_pitch_servo" joint="waist_pitch" kp="300" forcerange="-40 40"/>
    <position name="left_hip_roll_servo" joint="left_hip_roll" kp="300" forcerange="-70 70"/>
    <position name="left_hip_yaw_servo" joint="left_hip_yaw" kp="200" forcerange="-35 35"/>
    <position name="left_hip_pitch_servo" joint="left_hip_pitch" kp="150" gear="2" forcerange="-45 45"/>
    <motor name="left_knee_motor" joint="left_knee" gear="3" ctrlrange="-40 40"/>
    <motor name="left_ankle_pitch_motor" joint="left_ankle_pitch" gear="30" ctrlrange="-1.5 1.5"/>
    <position name="right_hip_roll_servo" joint="right_hip_roll" kp="300" forcerange="-70 70"/>
    <position name="right_hip_yaw_servo" joint="right_hip_yaw" kp="200" forcerange="-35 35"/>
    <position name="right_hip_pitch_servo" joint="right_hip_pitch" kp="150" gear="2" forcerange="-45 45"/>
    <motor name="right_knee_motor" joint="right_knee" gear="3" ctrlrange="-40 40"/>
    <motor name="right_ankle_pitch_motor" joint="right_ankle_pitch" gear="30" ctrlrange="-1.5 1.5"/>
  </actuator>
  <keyframe>
    <!-- Standing: hips 0.35 rad forward, knees 0.70 back, ankles level the soles on the
         floor (z = 0); arms a little out, elbows bent. Controls: the servos' targets. -->
    <key name="ready"
         qpos="0 0 0.7624 1 0 0 0 0 0 0 0 0.15 0 0.3 0 0.15 0 0.3 0 0 0.35 -0.7 -0.35 0 0 0 0.35 -0.7 -0.35 0"
         ctrl="0 0 0 0 0 0.175 0 0 0 0 0.175 0 0"/>
  </keyframe>
</mujoco>
