<!--
  mjcov differential-drive robot: a 0.30 m disc (robot-vacuum shape) with two motorised
  sphere tires and two frictionless casters. The body frame sits at axle height; place the
  robot at z = wheel radius (0.05 m) above the floor.

  Contacts, as measured in ../shared/FIELD-NOTES.md: tires and casters carry priority="1"
  so that their own friction wins contact mixing (casters with friction 0 do not brake);
  sphere tires track the kinematic model, cylinders scrub. Top speed v = r * tau / b
  = 0.05 * 0.5 / 0.05 = 0.5 m/s with wheel damping b.

  The rangefinder ring is added per environment by mjcov/mjcf.py: num_rangefinders sites,
  copies of ring_origin rotated about z, all at the chassis centre (inside the chassis, so
  no site can end up inside an obstacle), measuring along their +z axis.

  Collision bits: floor 1, obstacles 2. Tires and casters touch only the floor, the
  chassis touches obstacles (and the floor, should it flip).
-->
<mujoco model="diffdrive">
  <compiler angle="radian" meshdir="."/>

  <asset>
    <mesh name="chassis_shell" file="chassis_shell.stl"/>
    <material name="shell" rgba="0.85 0.86 0.9 1"/>
    <material name="tire" rgba="0.1 0.1 0.1 1"/>
    <material name="nose" rgba="0.9 0.3 0.1 1"/>
  </asset>

  <default>
    <default class="robot">
      <geom group="2"/>
      <site group="2"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" density="0"/>
      </default>
      <default class="chassis">
        <geom type="cylinder" size="0.15 0.05" contype="2" conaffinity="3" rgba="0 0 0 0"
              mass="2.5" friction="0.3"/>
      </default>
      <default class="tire">
        <geom type="sphere" size="0.05" contype="1" conaffinity="1" priority="1"
              friction="1 0.005 0.0001" mass="0.2" material="tire"/>
        <joint type="hinge" axis="0 1 0" damping="0.05" armature="0.001"/>
        <motor ctrlrange="-1 1" ctrllimited="true" gear="0.5"/>
      </default>
      <default class="caster">
        <geom type="sphere" size="0.02" contype="1" conaffinity="1" priority="1" condim="1"
              friction="0 0 0" mass="0.05" rgba="0.4 0.4 0.4 1"/>
      </default>
      <default class="ring">
        <site type="sphere" size="0.005" rgba="0.2 0.8 0.2 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="chassis" childclass="robot">
      <freejoint name="base"/>
      <geom name="chassis_collision" class="chassis" pos="0 0 0.04"/>
      <geom name="chassis_visual" class="visual" type="mesh" mesh="chassis_shell"
            pos="0 0 0.04" material="shell"/>
      <geom name="nose" class="visual" type="box" size="0.02 0.05 0.004" pos="0.11 0 0.093"
            material="nose"/>
      <site name="ring_origin" class="ring" pos="0 0 0.07"/>
      <site name="centre" pos="0 0 0" size="0.01"/>
      <geom name="caster_front" class="caster" pos="0.11 0 -0.03"/>
      <geom name="caster_back" class="caster" pos="-0.11 0 -0.03"/>
      <body name="left_wheel_body" pos="0 0.1 0">
        <joint name="left_wheel" class="tire"/>
        <geom name="left_tire" class="tire"/>
      </body>
      <body name="right_wheel_body" pos="0 -0.1 0">
        <joint name="right_wheel" class="tire"/>
        <geom name="right_tire" class="tire"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="left_motor" joint="left_wheel" class="tire"/>
    <motor name="right_motor" joint="right_wheel" class="tire"/>
  </actuator>
</mujoco>
