<!-- Chekhov biped: a ~40 kg torque-controlled 3-D biped, legs ~0.8 m, 12 actuated joints.
     Our own model: primitives only, no meshes. Frames: x forward, y left, z up.
     Collision: the geoms of the robot with the floor and a ball (the robot's own geoms
     do not collide with each other); the feet touch the ground through four small
     spheres at the sole corners, whose lowest points carry the sites used by the
     whole-body controller as contact points, and kick through a plate at the toe. -->
<mujoco model="chekhov_biped">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" cone="pyramidal" gravity="0 0 -9.81"/>
  <size memory="2M"/>

  <visual>
    <global offwidth="640" offheight="480"/>
    <quality shadowsize="0"/>
  </visual>

  <default>
    <joint damping="0.5" armature="0.02" limited="true"/>
    <geom contype="0" conaffinity="1" condim="3" friction="1.0 0.005 0.0001" rgba="0.6 0.65 0.75 1"/>
    <motor ctrllimited="true"/>
    <default class="corner">
      <geom type="sphere" size="0.01" mass="0.01" solref="0.008 1" solimp="0.95 0.99 0.001"
            rgba="0.2 0.2 0.2 1"/>
    </default>
    <default class="contact_point">
      <site type="sphere" size="0.004" rgba="1 0.3 0.3 1"/>
    </default>
    <!-- The kick plate: a massless box across the toe, 2 to 16 cm above the sole (the
         ball's centre is 11 cm up; the corner spheres would strike it far below its
         centre and chip it). It collides like the rest of the robot (the floor, the
         ball). Its contact is its own (priority) and springy: a boot on a football
         rebounds; driven at 1.8 m/s into a resting ball it gives it 2.15 m/s (MuJoCo's
         default, critically damped contact: 1.49 m/s). -->
    <default class="kick_plate">
      <geom type="box" size="0.01 0.05 0.07" pos="0.15 0 0.03" mass="0" priority="1"
            solref="0.005 0.2" rgba="0.9 0.5 0.1 1"/>
    </default>
  </default>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.85 0.85 0.85" rgb2="0.7 0.7 0.7"
             width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="8 8" reflectance="0"/>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.65 0.75 0.9" rgb2="0.25 0.3 0.4"
             width="256" height="256"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 4" dir="0 0 -1" directional="true" castshadow="false"/>
    <geom name="floor" type="plane" size="20 20 0.1" material="grid" contype="1" conaffinity="1"/>
    <camera name="side" pos="0.1 -2.4 0.7" xyaxes="1 0 0 0 0 1" mode="trackcom"/>
    <camera name="front" pos="2.4 0 0.7" xyaxes="0 1 0 0 0 1" mode="trackcom"/>

    <body name="pelvis" pos="0 0 0.90">
      <freejoint name="root"/>
      <geom name="pelvis" type="box" size="0.08 0.14 0.05" mass="10"/>
      <geom name="torso" type="box" size="0.08 0.13 0.18" pos="0 0 0.25" mass="11.4"
            rgba="0.45 0.5 0.65 1"/>
      <site name="pelvis" pos="0 0 0" size="0.01"/>

      <!-- left leg -->
      <body name="l_hip_yaw" pos="0 0.1 -0.05">
        <joint name="l_hip_yaw" axis="0 0 1" range="-0.8 0.8"/>
        <geom name="l_hip_yaw" type="sphere" size="0.04" mass="0.5"/>
        <body name="l_hip_roll">
          <joint name="l_hip_roll" axis="1 0 0" range="-0.6 0.8"/>
          <geom name="l_hip_roll" type="sphere" size="0.04" mass="0.5"/>
          <body name="l_thigh">
            <joint name="l_hip_pitch" axis="0 1 0" range="-2.0 0.8"/>
            <geom name="l_thigh" type="capsule" fromto="0 0 -0.02 0 0 -0.38" size="0.045" mass="4"/>
            <body name="l_shank" pos="0 0 -0.4">
              <joint name="l_knee" axis="0 1 0" range="0 2.4"/>
              <geom name="l_shank" type="capsule" fromto="0 0 -0.02 0 0 -0.38" size="0.04" mass="3"/>
              <body name="l_ankle" pos="0 0 -0.4">
                <joint name="l_ankle_pitch" axis="0 1 0" range="-1.0 1.0"/>
                <geom name="l_ankle" type="sphere" size="0.025" mass="0.3"/>
                <body name="l_foot">
                  <joint name="l_ankle_roll" axis="1 0 0" range="-0.6 0.6"/>
                  <geom name="l_foot" type="box" size="0.11 0.05 0.015" pos="0.03 0 -0.04"
                        mass="1.0" contype="0" conaffinity="0"/>
                  <geom name="l_c0" class="corner" pos="0.13 0.04 -0.05"/>
                  <geom name="l_c1" class="corner" pos="0.13 -0.04 -0.05"/>
                  <geom name="l_c2" class="corner" pos="-0.07 -0.04 -0.05"/>
                  <geom name="l_c3" class="corner" pos="-0.07 0.04 -0.05"/>
                  <geom name="l_kick_plate" class="kick_plate"/>
                  <site name="l_c0" class="contact_point" pos="0.13 0.04 -0.06"/>
                  <site name="l_c1" class="contact_point" pos="0.13 -0.04 -0.06"/>
                  <site name="l_c2" class="contact_point" pos="-0.07 -0.04 -0.06"/>
                  <site name="l_c3" class="contact_point" pos="-0.07 0.04 -0.06"/>
                  <site name="l_sole" pos="0.03 0 -0.06" size="0.005"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <!-- right leg: the mirror image of the left one about the x-z plane -->
      <body name="r_hip_yaw" pos="0 -0.1 -0.05">
        <joint name="r_hip_yaw" axis="0 0 1" range="-0.8 0.8"/>
        <geom name="r_hip_yaw" type="sphere" size="0.04" mass="0.5"/>
        <body name="r_hip_roll">
          <joint name="r_hip_roll" axis="1 0 0" range="-0.8 0.6"/>
          <geom name="r_hip_roll" type="sphere" size="0.04" mass="0.5"/>
          <body name="r_thigh">
            <joint name="r_hip_pitch" axis="0 1 0" range="-2.0 0.8"/>
            <geom name="r_thigh" type="capsule" fromto="0 0 -0.02 0 0 -0.38" size="0.045" mass="4"/>
            <body name="r_shank" pos="0 0 -0.4">
              <joint name="r_knee" axis="0 1 0" range="0 2.4"/>
              <geom name="r_shank" type="capsule" fromto="0 0 -0.02 0 0 -0.38" size="0.04" mass="3"/>
              <body name="r_ankle" pos="0 0 -0.4">
                <joint name="r_ankle_pitch" axis="0 1 0" range="-1.0 1.0"/>
                <geom name="r_ankle" type="sphere" size="0.025" mass="0.3"/>
                <body name="r_foot">
                  <joint name="r_ankle_roll" axis="1 0 0" range="-0.6 0.6"/>
                  <geom name="r_foot" type="box" size="0.11 0.05 0.015" pos="0.03 0 -0.04"
                        mass="1.0" contype="0" conaffinity="0"/>
                  <geom name="r_c0" class="corner" pos="0.13 0.04 -0.05"/>
                  <geom name="r_c1" class="corner" pos="0.13 -0.04 -0.05"/>
                  <geom name="r_c2" class="corner" pos="-0.07 -0.04 -0.05"/>
                  <geom name="r_c3" class="corner" pos="-0.07 0.04 -0.05"/>
                  <geom name="r_kick_plate" class="kick_plate"/>
                  <site name="r_c0" class="contact_point" pos="0.13 0.04 -0.06"/>
                  <site name="r_c1" class="contact_point" pos="0.13 -0.04 -0.06"/>
                  <site name="r_c2" class="contact_point" pos="-0.07 -0.04 -0.06"/>
                  <site name="r_c3" class="contact_point" pos="-0.07 0.04 -0.06"/>
                  <site name="r_sole" pos="0.03 0 -0.06" size="0.005"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="l_hip_yaw" joint="l_hip_yaw" ctrlrange="-60 60"/>
    <motor name="l_hip_roll" joint="l_hip_roll" ctrlrange="-150 150"/>
    <motor name="l_hip_pitch" joint="l_hip_pitch" ctrlrange="-150 150"/>
    <motor name="l_knee" joint="l_knee" ctrlrange="-200 200"/>
    <motor name="l_ankle_pitch" joint="l_ankle_pitch" ctrlrange="-100 100"/>
    <motor name="l_ankle_roll" joint="l_ankle_roll" ctrlrange="-60 60"/>
    <motor name="r_hip_yaw" joint="r_hip_yaw" ctrlrange="-60 60"/>
    <motor name="r_hip_roll" joint="r_hip_roll" ctrlrange="-150 150"/>
    <motor name="r_hip_pitch" joint="r_hip_pitch" ctrlrange="-150 150"/>
    <motor name="r_knee" joint="r_knee" ctrlrange="-200 200"/>
    <motor name="r_ankle_pitch" joint="r_ankle_pitch" ctrlrange="-100 100"/>
    <motor name="r_ankle_roll" joint="r_ankle_roll" ctrlrange="-60 60"/>
  </actuator>

  <keyframe>
    <key name="stand" qpos="0 0 0.8614 1 0 0 0  0 0 -0.35 0.7 -0.35 0  0 0 -0.35 0.7 -0.35 0"/>
  </keyframe>
</mujoco>
