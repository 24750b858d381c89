<?xml version="1.0"?>
<!-- A small arm for predik's tests: a prismatic lift, a continuous base turn, two revolute
     joints. Kinematics only (no inertia, no meshes). -->
<robot name="prc_arm">
  <link name="base"/>
  <link name="column"/>
  <link name="turret"/>
  <link name="upper_arm"/>
  <link name="forearm"/>
  <link name="tool"/>
  <joint name="lift" type="prismatic">
    <parent link="base"/><child link="column"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.2" upper="0.3" velocity="0.5" effort="100"/>
  </joint>
  <joint name="turn" type="continuous">
    <parent link="column"/><child link="turret"/>
    <origin xyz="0.02 0 0.2" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit velocity="2.0" effort="100"/>
  </joint>
  <joint name="shoulder" type="revolute">
    <parent link="turret"/><child link="upper_arm"/>
    <origin xyz="0.05 0.01 0.05" rpy="0.1 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" velocity="1.5" effort="100"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/><child link="forearm"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" velocity="1.5" effort="100"/>
  </joint>
  <joint name="flange" type="fixed">
    <parent link="forearm"/><child link="tool"/>
    <origin xyz="0.25 0 0.03" rpy="0 0.3 0"/>
  </joint>
</robot>
