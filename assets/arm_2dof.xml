<!-- arm-reach: planar 2-DoF arm (SPEC section 2).
     Two hinge joints about z, links of 0.10 m, reach 0.20 m. Each joint is driven by a
     position servo whose set-point the task moves by at most 1 degree per control step.
     Conventions (docs/ASSETS.md): sites `fingertip` and `target`, body `base`, mocap body
     `target_body`, custom numeric `reach`, custom text `target_frame`. -->
<mujoco model="arm_2dof">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>

  <custom>
    <numeric name="reach" data="0.2"/>
    <text name="target_frame" data="polar"/>
  </custom>

  <visual>
    <global offwidth="640" offheight="640"/>
    <quality shadowsize="0" offsamples="0"/>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6" specular="0 0 0"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1=".92 .92 .92" rgb2=".82 .82 .82"
             width="256" height="256" mark="edge" markrgb=".7 .7 .7"/>
    <material name="grid" texture="grid" texrepeat="8 8" reflectance="0"/>
    <material name="link" rgba=".2 .4 .8 1"/>
    <material name="joint" rgba=".15 .15 .15 1"/>
    <material name="tip" rgba="1 .5 0 1"/>
    <material name="target" rgba=".9 .1 .1 .55"/>
  </asset>

  <default>
    <default class="arm">
      <joint type="hinge" axis="0 0 1" damping="0.001" armature="0.0001"/>
      <position kp="2" dampratio="1"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="1" material="link"/>
      </default>
    </default>
  </default>

  <worldbody>
    <light name="top" pos="0 0 1" dir="0 0 -1" castshadow="false"/>
    <geom name="floor" type="plane" pos="0 0 -0.02" size="0.3 0.3 0.01" material="grid"
          contype="0" conaffinity="0"/>
    <camera name="top" pos="0 0 0.62" xyaxes="1 0 0 0 1 0" fovy="45"/>
    <camera name="oblique" pos="0 -0.45 0.4" xyaxes="1 0 0 0 0.67 0.74" fovy="45"/>

    <body name="base" childclass="arm">
      <geom name="base" class="visual" type="cylinder" size="0.015 0.01" material="joint"/>
      <body name="upper_arm">
        <joint name="shoulder"/>
        <geom name="upper_arm" class="visual" type="capsule" fromto="0 0 0 0.1 0 0" size="0.008"/>
        <body name="lower_arm" pos="0.1 0 0">
          <joint name="elbow" range="-2.96706 2.96706"/>
          <geom name="elbow" class="visual" type="cylinder" size="0.011 0.009" material="joint"/>
          <geom name="lower_arm" class="visual" type="capsule" fromto="0 0 0 0.1 0 0" size="0.007"/>
          <site name="fingertip" pos="0.1 0 0" size="0.005" material="tip"/>
        </body>
      </body>
    </body>

    <body name="target_body" mocap="true" pos="0.1 0.1 0">
      <site name="target" type="sphere" size="0.01" material="target"/>
    </body>
  </worldbody>

  <actuator>
    <position name="shoulder" joint="shoulder" class="arm"/>
    <position name="elbow" joint="elbow" class="arm" ctrlrange="-2.96706 2.96706"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0" ctrl="0 0"/>
  </keyframe>
</mujoco>
