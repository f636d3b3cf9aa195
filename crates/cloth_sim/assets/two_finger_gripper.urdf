<?xml version="1.0"?>
<!--
  drape's default two-finger parallel gripper, built from primitives only (no mesh files).
  Frames follow the ROS tool convention: the tool link `tool0` sits at the pinch point between
  the fingertips, its +z axis is the approach direction (wrist → fingertips), the jaws close
  along x. Lengths in metres. The finger joints are prismatic; at q = 0 the jaws are closed on
  the cloth with a 10 mm opening (room for both garment layers). The fingertips reach 20 mm
  past the pinch point, which is the jaw radius cloth_sim uses for the hold.
-->
<robot name="drape_two_finger_gripper">
  <link name="gripper_base">
    <visual>
      <origin xyz="0 0 -0.125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.05"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 -0.125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.05"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 -0.09" rpy="0 0 0"/>
      <geometry><box size="0.09 0.04 0.02"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 -0.09" rpy="0 0 0"/>
      <geometry><box size="0.09 0.04 0.02"/></geometry>
    </collision>
  </link>
  <link name="left_finger">
    <visual>
      <origin xyz="0 0 0.0" rpy="0 0 0"/>
      <geometry><box size="0.01 0.04 0.10"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.0" rpy="0 0 0"/>
      <geometry><box size="0.01 0.04 0.10"/></geometry>
    </collision>
  </link>
  <link name="right_finger">
    <visual>
      <origin xyz="0 0 0.0" rpy="0 0 0"/>
      <geometry><box size="0.01 0.04 0.10"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.0" rpy="0 0 0"/>
      <geometry><box size="0.01 0.04 0.10"/></geometry>
    </collision>
  </link>
  <link name="tool0"/>
  <joint name="left_finger_joint" type="prismatic">
    <parent link="gripper_base"/>
    <child link="left_finger"/>
    <origin xyz="0.01 0 -0.03" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.04" effort="40" velocity="0.1"/>
  </joint>
  <joint name="right_finger_joint" type="prismatic">
    <parent link="gripper_base"/>
    <child link="right_finger"/>
    <origin xyz="-0.01 0 -0.03" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="0" upper="0.04" effort="40" velocity="0.1"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="gripper_base"/>
    <child link="tool0"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
</robot>
