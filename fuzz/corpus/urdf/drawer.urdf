<?xml version="1.0"?>
<!-- Low cabinet with one top drawer and a horizontal bar handle. Frame: x out of the drawer front, z up, origin at the carcass bottom centre. Handle frame at the bar centre, y along the bar -->
<robot name="drawer">
  <link name="drawer_cabinet">
    <collision>
      <origin xyz="-0.225 0.241 0.225" rpy="0 0 0"/>
      <geometry><box size="0.45 0.018 0.45"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.225 -0.241 0.225" rpy="0 0 0"/>
      <geometry><box size="0.45 0.018 0.45"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.225 0 0.441" rpy="0 0 0"/>
      <geometry><box size="0.45 0.5 0.018"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.01 0 0.15000000000000002" rpy="0 0 0"/>
      <geometry><box size="0.02 0.5 0.30000000000000004"/></geometry>
    </collision>
  </link>
  <joint name="drawer_slide" type="prismatic">
    <parent link="drawer_cabinet"/>
    <child link="drawer"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1.0 0 0"/>
    <limit lower="0" upper="0.4" effort="100" velocity="2"/>
  </joint>
  <link name="drawer">
    <collision>
      <origin xyz="0.01 0 0.385" rpy="0 0 0"/>
      <geometry><box size="0.02 0.46 0.13"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.2 0 0.325" rpy="0 0 0"/>
      <geometry><box size="0.4 0.44 0.012"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.2 0.21 0.38" rpy="0 0 0"/>
      <geometry><box size="0.4 0.012 0.1"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.2 -0.21 0.38" rpy="0 0 0"/>
      <geometry><box size="0.4 0.012 0.1"/></geometry>
    </collision>
  </link>
  <joint name="drawer_handle_joint" type="fixed">
    <parent link="drawer"/>
    <child link="drawer_handle"/>
    <origin xyz="0.06 0 0.43" rpy="0 0 0"/>
  </joint>
  <link name="drawer_handle">
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.008" length="0.14"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.02 0.06 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.006" length="0.04"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.02 -0.06 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.006" length="0.04"/></geometry>
    </collision>
  </link>
</robot>
