<!-- arm-reach: spatial 6-DoF arm (SPEC section 9).
     Base yaw, shoulder and elbow pitch, three wrist joints (roll, pitch, roll); upper arm
     0.22 m, forearm 0.20 m, tool 0.08 m: reach 0.50 m about the shoulder, which sits at the
     origin of the `base` body on a pedestal. Gravity is on; the position servos hold the arm.
     Conventions (docs/ASSETS.md): sites `fingertip` and `target`, body `base`, mocap body
     `target_body`, custom numeric `reach`, custom text `target_frame`. -->
<mujoco model="arm_6dof">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" gravity="0 0 -9.81"/>

  <custom>
    <numeric name="reach" data="0.5"/>
    <text name="target_frame" data="spherical"/>
  </custom>

  <visual>
    <global offwidth="640" offheight="640"/>
    <quality shadowsize="0" offsamples="0"/>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6" specular="0 0 0"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1=".92 .92 .92" rgb2=".82 .82 .82"
             width="256" height="256" mark="edge" markrgb=".7 .7 .7"/>
    <material name="grid" texture="grid" texrepeat="10 10" reflectance="0"/>
    <material name="link" rgba=".2 .4 .8 1"/>
    <material name="wrist" rgba=".3 .55 .9 1"/>
    <material name="joint" rgba=".15 .15 .15 1"/>
    <material name="tip" rgba="1 .5 0 1"/>
    <material name="target" rgba=".9 .1 .1 .55"/>
  </asset>

  <default>
    <default class="arm">
      <joint type="hinge" damping="0.01" armature="0.01"/>
      <geom contype="0" conaffinity="0" group="1" material="link" density="1000"/>
      <default class="large">
        <position kp="150" dampratio="1"/>
      </default>
      <default class="small">
        <position kp="30" dampratio="1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <light name="top" pos="0 0 1.5" dir="0 0 -1" castshadow="false"/>
    <geom name="floor" type="plane" pos="0 0 -0.3" size="0.8 0.8 0.01" material="grid"
          contype="0" conaffinity="0"/>
    <geom name="pedestal" type="cylinder" fromto="0 0 -0.3 0 0 -0.04" size="0.035"
          material="joint" contype="0" conaffinity="0"/>
    <camera name="top" pos="0 0 1.35" xyaxes="1 0 0 0 1 0" fovy="45"/>
    <camera name="oblique" pos="0.9 -0.9 0.7" xyaxes="0.707 0.707 0 -0.38 0.38 0.84" fovy="45"/>

    <body name="base" childclass="arm">
      <joint name="base_yaw" axis="0 0 1"/>
      <geom name="base" type="cylinder" size="0.03 0.03" material="joint"/>
      <body name="upper_arm">
        <joint name="shoulder" axis="0 1 0" range="-1.745 1.745"/>
        <geom name="upper_arm" type="capsule" fromto="0 0 0 0.22 0 0" size="0.02"/>
        <body name="forearm" pos="0.22 0 0">
          <joint name="elbow" axis="0 1 0" range="-2.618 2.618"/>
          <geom name="elbow" type="cylinder" fromto="0 -0.025 0 0 0.025 0" size="0.022"
                material="joint"/>
          <geom name="forearm" type="capsule" fromto="0 0 0 0.2 0 0" size="0.017"/>
          <body name="wrist" pos="0.2 0 0">
            <joint name="wrist_roll" axis="1 0 0"/>
            <joint name="wrist_pitch" axis="0 1 0" range="-2.094 2.094"/>
            <joint name="wrist_twist" axis="1 0 0"/>
            <geom name="wrist" type="sphere" size="0.02" material="joint"/>
            <geom name="tool" type="capsule" fromto="0 0 0 0.08 0 0" size="0.01"
                  material="wrist"/>
            <geom name="tool_fin" type="box" pos="0.04 0 0.012" size="0.02 0.002 0.01"
                  material="wrist"/>
            <site name="fingertip" pos="0.08 0 0" size="0.008" material="tip"/>
          </body>
        </body>
      </body>
    </body>

    <body name="target_body" mocap="true" pos="0.3 0 0.1">
      <site name="target" type="sphere" size="0.025" material="target"/>
    </body>
  </worldbody>

  <actuator>
    <position name="base_yaw" joint="base_yaw" class="large"/>
    <position name="shoulder" joint="shoulder" class="large" ctrlrange="-1.745 1.745"/>
    <position name="elbow" joint="elbow" class="large" ctrlrange="-2.618 2.618"/>
    <position name="wrist_roll" joint="wrist_roll" class="small"/>
    <position name="wrist_pitch" joint="wrist_pitch" class="small" ctrlrange="-2.094 2.094"/>
    <position name="wrist_twist" joint="wrist_twist" class="small"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0 0 0 0 0" ctrl="0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
