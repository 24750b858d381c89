<?xml version="1.0"?>
<!-- tests/data/mimic_arm.urdf with collision geometry (cylinders and spheres) on its links:
     "coupled" follows "elbow", finger_b mirrors finger_a. -->
<robot name="mimic_bodies">
  <link name="base"><collision><origin xyz="0 0 0.07"/><geometry><cylinder radius="0.06" length="0.14"/></geometry></collision></link>
  <link name="turret"/>
  <link name="upper_arm"><collision><origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.04" length="0.3"/></geometry></collision></link>
  <link name="forearm"><collision><origin xyz="0.1 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.035" length="0.2"/></geometry></collision></link>
  <link name="hand"><collision><origin xyz="0.05 0 0"/><geometry><sphere radius="0.04"/></geometry></collision></link>
  <link name="wrist"/>
  <link name="tool"/>
  <link name="finger_a"><collision><origin xyz="0.02 0 0"/><geometry><sphere radius="0.01"/></geometry></collision></link>
  <link name="finger_b"><collision><origin xyz="0.02 0 0"/><geometry><sphere radius="0.01"/></geometry></collision></link>
  <joint name="yaw" type="revolute">
    <parent link="base"/><child link="turret"/>
    <origin xyz="0 0 0.15" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" velocity="1.5" effort="100"/>
  </joint>
  <joint name="shoulder" type="revolute">
    <parent link="turret"/><child link="upper_arm"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" velocity="1.5" effort="100"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/><child link="forearm"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" velocity="1.5" effort="100"/>
  </joint>
  <joint name="coupled" type="revolute">
    <parent link="forearm"/><child link="hand"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="0.6" velocity="0.5" effort="100"/>
    <mimic joint="elbow" multiplier="0.5" offset="0.1"/>
  </joint>
  <joint name="roll" type="revolute">
    <parent link="hand"/><child link="wrist"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3.0" upper="3.0" velocity="2.0" effort="100"/>
  </joint>
  <joint name="flange" type="fixed">
    <parent link="wrist"/><child link="tool"/>
    <origin xyz="0.08 0.02 0.01" rpy="0 0 0"/>
  </joint>
  <joint name="finger_a_joint" type="prismatic">
    <parent link="wrist"/><child link="finger_a"/>
    <origin xyz="0.05 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" velocity="0.1" effort="10"/>
  </joint>
  <joint name="finger_b_joint" type="prismatic">
    <parent link="wrist"/><child link="finger_b"/>
    <origin xyz="0.05 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.04" upper="0" velocity="0.1" effort="10"/>
    <mimic joint="finger_a_joint" multiplier="-1" offset="0"/>
  </joint>
</robot>
