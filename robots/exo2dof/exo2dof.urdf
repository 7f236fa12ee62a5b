<?xml version="1.0"?>
<!--
  Two-DoF upper-limb exoskeleton of the paper "Adaptive Fuzzy-Region-Based Control of
  Euler-Lagrange Systems With Kinematically Singular Configurations" (Sec. V, Fig. 6):
  shoulder joint q1 and elbow joint q2, link lengths l1 = 0.27 m and l2 = 0.34 m.
  The arm moves in the vertical x-z plane: both joint axes are along -y, so a positive angle
  turns the arm from +x towards +z (up) and Pinocchio's default gravity (-z) loads both joints.
  At q = 0 the arm is stretched horizontally along +x. Numbers and their sources: README.md.
-->
<robot name="exo2dof">
  <material name="frame_grey"><color rgba="0.55 0.57 0.60 1.0"/></material>
  <material name="upper_blue"><color rgba="0.20 0.45 0.80 1.0"/></material>
  <material name="fore_orange"><color rgba="0.90 0.50 0.15 1.0"/></material>
  <material name="joint_dark"><color rgba="0.15 0.15 0.18 1.0"/></material>
  <material name="tool_red"><color rgba="0.85 0.10 0.10 1.0"/></material>

  <link name="base_link">
    <visual>
      <origin xyz="0 0.06 0" rpy="0 0 0"/>
      <geometry><box size="0.12 0.04 0.12"/></geometry>
      <material name="frame_grey"/>
    </visual>
  </link>

  <joint name="q1" type="revolute">
    <parent link="base_link"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="40.0" velocity="6.0"/>
  </joint>

  <link name="upper_arm">
    <inertial>
      <origin xyz="0.11772 0 0" rpy="0 0 0"/>
      <mass value="2.1"/>
      <inertia ixx="0.0012" ixy="0" ixz="0" iyy="0.015873" iyz="0" izz="0.015873"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.04" length="0.07"/></geometry>
      <material name="joint_dark"/>
    </visual>
    <visual>
      <origin xyz="0.135 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03" length="0.27"/></geometry>
      <material name="upper_blue"/>
    </visual>
  </link>

  <joint name="q2" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.27 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="40.0" velocity="6.0"/>
  </joint>

  <link name="forearm">
    <inertial>
      <origin xyz="0.23188 0 0" rpy="0 0 0"/>
      <mass value="1.65"/>
      <inertia ixx="0.0009" ixy="0" ixz="0" iyy="0.041777" iyz="0" izz="0.041777"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.035" length="0.065"/></geometry>
      <material name="joint_dark"/>
    </visual>
    <visual>
      <origin xyz="0.17 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.025" length="0.34"/></geometry>
      <material name="fore_orange"/>
    </visual>
  </link>

  <joint name="tool_joint" type="fixed">
    <parent link="forearm"/>
    <child link="tool"/>
    <origin xyz="0.34 0 0" rpy="0 0 0"/>
  </joint>

  <link name="tool">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.03"/></geometry>
      <material name="tool_red"/>
    </visual>
  </link>
</robot>
