<?xml version="1.0"?>
<!-- Hinged door with a lever handle in its frame (reference dimensions). Frame: x towards the side the door opens to, z up, origin on the floor at the hinge. Handle frame at the lever centre, axes as the door's -->
<robot name="door">
  <link name="door_frame">
    <collision>
      <origin xyz="-0.05 -0.05 1.135" rpy="0 0 0"/>
      <geometry><box size="0.1 0.1 2.27"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.05 0.9700000000000001 1.135" rpy="0 0 0"/>
      <geometry><box size="0.1 0.1 2.27"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.05 0.46 2.32" rpy="0 0 0"/>
      <geometry><box size="0.1 1.12 0.1"/></geometry>
    </collision>
  </link>
  <joint name="door_hinge" type="revolute">
    <parent link="door_frame"/>
    <child link="door_panel"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1.0"/>
    <limit lower="0" upper="2.0943951023931953" effort="100" velocity="2"/>
  </joint>
  <link name="door_panel">
    <collision>
      <origin xyz="-0.0174 0.46 1.035" rpy="0 0 0"/>
      <geometry><box size="0.0348 0.914 2.05"/></geometry>
    </collision>
  </link>
  <joint name="handle_joint" type="fixed">
    <parent link="door_panel"/>
    <child link="door_handle"/>
    <origin xyz="0.057 0.7999999999999999 0.95" rpy="0 0 0"/>
  </joint>
  <link name="door_handle">
    <collision>
      <origin xyz="-0.033 0.05 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.015" length="0.08"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.014 0.1 0.03"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.023 -0.036000000000000004 0" rpy="0 0 0"/>
      <geometry><box size="0.06 0.028 0.02"/></geometry>
    </collision>
  </link>
</robot>
