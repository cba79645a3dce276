<?xml version="1.0"?>
<!-- Kitchen cupboard with two doors (reference dimensions). Frame: x out of the doors, z up, origin at the carcass bottom centre. Handle frames: x out, y along the bar, z up -->
<robot name="cabinet">
  <link name="cabinet">
    <collision>
      <origin xyz="0 0 0.021" rpy="0 0 0"/>
      <geometry><box size="0.242 0.626 0.018"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.244" rpy="0 0 0"/>
      <geometry><box size="0.242 0.626 0.018"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.547" rpy="0 0 0"/>
      <geometry><box size="0.242 0.626 0.018"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.685" rpy="0 0 0"/>
      <geometry><box size="0.242 0.626 0.018"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0.322 0.347" rpy="0 0 0"/>
      <geometry><box size="0.242 0.018 0.694"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 -0.322 0.347" rpy="0 0 0"/>
      <geometry><box size="0.242 0.018 0.694"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.11599999999999999 0 0.347" rpy="0 0 0"/>
      <geometry><box size="0.01 0.662 0.694"/></geometry>
    </collision>
  </link>
  <joint name="right_door_hinge" type="revolute">
    <parent link="cabinet"/>
    <child link="right_door"/>
    <origin xyz="0.146 0.31 0" rpy="0 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="0" upper="1.5707963267948966" effort="100" velocity="2"/>
  </joint>
  <link name="right_door">
    <collision>
      <origin xyz="-0.013999999999999985 -0.142 0.347" rpy="0 0 0"/>
      <geometry><box size="0.022 0.325 0.694"/></geometry>
    </collision>
  </link>
  <joint name="right_handle_joint" type="fixed">
    <parent link="right_door"/>
    <child link="right_handle"/>
    <origin xyz="0.026999999999999996 -0.194 0.325" rpy="0 0 0"/>
  </joint>
  <link name="right_handle">
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.008" length="0.22"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.015 -0.07500000000000001 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.006" length="0.03"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.015 0.06899999999999999 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.006" length="0.03"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 -0.07500000000000001 -0.21250000000000002" rpy="0 0 0"/>
      <geometry><cylinder radius="0.004" length="0.108"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.009999999999999981 -0.07500000000000001 0.2" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.0225" length="0.015"/></geometry>
    </collision>
  </link>
  <joint name="left_door_hinge" type="revolute">
    <parent link="cabinet"/>
    <child link="left_door"/>
    <origin xyz="0.146 -0.31 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1.0"/>
    <limit lower="0" upper="1.5707963267948966" effort="100" velocity="2"/>
  </joint>
  <link name="left_door">
    <collision>
      <origin xyz="-0.013999999999999985 0.142 0.347" rpy="0 0 0"/>
      <geometry><box size="0.022 0.325 0.694"/></geometry>
    </collision>
  </link>
  <joint name="left_handle_joint" type="fixed">
    <parent link="left_door"/>
    <child link="left_handle"/>
    <origin xyz="0.026999999999999996 0.2365 0.325" rpy="0 0 0"/>
  </joint>
  <link name="left_handle">
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.008" length="0.135"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.015 -0.05 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.006" length="0.03"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.015 0.05 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.006" length="0.03"/></geometry>
    </collision>
  </link>
</robot>
