<?xml version="1.0"?>
<!-- Wall cupboard with one door and a vertical bar handle. Frame: x out of the door, z up, origin at the carcass bottom centre; hinge on the -y edge. Handle frame at the bar centre -->
<robot name="cupboard">
  <link name="cupboard">
    <collision>
      <origin xyz="-0.175 0.17099999999999999 0.3" rpy="0 0 0"/>
      <geometry><box size="0.35 0.018 0.6"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.175 -0.17099999999999999 0.3" rpy="0 0 0"/>
      <geometry><box size="0.35 0.018 0.6"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.175 0 0.009" rpy="0 0 0"/>
      <geometry><box size="0.35 0.36 0.018"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.175 0 0.591" rpy="0 0 0"/>
      <geometry><box size="0.35 0.36 0.018"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.345 0 0.3" rpy="0 0 0"/>
      <geometry><box size="0.01 0.36 0.6"/></geometry>
    </collision>
  </link>
  <joint name="cupboard_hinge" type="revolute">
    <parent link="cupboard"/>
    <child link="cupboard_door"/>
    <origin xyz="0 -0.18 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1.0"/>
    <limit lower="0" upper="2.0943951023931953" effort="100" velocity="2"/>
  </joint>
  <link name="cupboard_door">
    <collision>
      <origin xyz="0.01 0.18 0.3" rpy="0 0 0"/>
      <geometry><box size="0.02 0.36 0.6"/></geometry>
    </collision>
  </link>
  <joint name="cupboard_handle_joint" type="fixed">
    <parent link="cupboard_door"/>
    <child link="cupboard_handle"/>
    <origin xyz="0.07 0.3 0.3" rpy="0 0 0"/>
  </joint>
  <link name="cupboard_handle">
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.18"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.025 0 0.075" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.007" length="0.05"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.025 0 -0.075" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.007" length="0.05"/></geometry>
    </collision>
  </link>
</robot>
