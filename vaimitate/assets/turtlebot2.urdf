<?xml version="1.0"?>
<!-- A TurtleBot 2 at its published dimensions: Kobuki base (radius 0.177 m), two drive wheels
     (radius 0.035 m, separation 0.23 m), two casters, plates up to 0.40 m. Written for vaimitate
     because pybullet_data ships no TurtleBot. The camera is not a link: it is placed in code
     0.29 m above the floor, looking along the base's x axis. -->
<robot name="turtlebot2">
  <link name="base_link">
    <!-- inertial frame at the link origin: pybullet places a base by its inertial frame, so an
         offset here would sink the robot into the floor when its pose is set -->
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="2.4"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.04"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.05"/>
      <geometry><cylinder radius="0.177" length="0.07"/></geometry>
      <material name="dark"><color rgba="0.2 0.2 0.2 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0.25"/>
      <geometry><cylinder radius="0.16" length="0.3"/></geometry>
      <material name="grey"><color rgba="0.6 0.6 0.6 1"/></material>
    </visual>
    <!-- one collision cylinder from 0.015 m to 0.40 m: the whole robot's footprint, off the floor -->
    <collision>
      <origin xyz="0 0 0.2075"/>
      <geometry><cylinder radius="0.177" length="0.385"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.13 0 0.01"/>
      <geometry><sphere radius="0.01"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.13 0 0.01"/>
      <geometry><sphere radius="0.01"/></geometry>
    </collision>
  </link>
  <link name="wheel_left">
    <inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <visual><origin rpy="1.5708 0 0"/><geometry><cylinder radius="0.035" length="0.02"/></geometry></visual>
    <collision><origin rpy="1.5708 0 0"/><geometry><cylinder radius="0.035" length="0.02"/></geometry></collision>
  </link>
  <link name="wheel_right">
    <inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <visual><origin rpy="1.5708 0 0"/><geometry><cylinder radius="0.035" length="0.02"/></geometry></visual>
    <collision><origin rpy="1.5708 0 0"/><geometry><cylinder radius="0.035" length="0.02"/></geometry></collision>
  </link>
  <joint name="wheel_left_joint" type="continuous">
    <parent link="base_link"/><child link="wheel_left"/>
    <origin xyz="0 0.115 0.035"/><axis xyz="0 1 0"/>
  </joint>
  <joint name="wheel_right_joint" type="continuous">
    <parent link="base_link"/><child link="wheel_right"/>
    <origin xyz="0 -0.115 0.035"/><axis xyz="0 1 0"/>
  </joint>
</robot>
