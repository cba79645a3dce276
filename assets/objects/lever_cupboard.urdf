<?xml version="1.0"?>
<!-- Tall cupboard, one door with a lever handle that turns (its own joint). Frame: x out of the door, z up, origin at the carcass bottom centre; hinge on the -y edge. Lever frame on the door's face at the lever's axis: x out, y along the door, z up -->
<robot name="lever_cupboard">
  <link name="lever_cupboard">
    <collision>
      <origin xyz="-0.2 0.241 0.5" rpy="0 0 0"/>
      <geometry><box size="0.4 0.018 1.0"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.2 -0.241 0.5" rpy="0 0 0"/>
      <geometry><box size="0.4 0.018 1.0"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.2 0 0.009" rpy="0 0 0"/>
      <geometry><box size="0.4 0.5 0.018"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.2 0 0.991" rpy="0 0 0"/>
      <geometry><box size="0.4 0.5 0.018"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.395 0 0.5" rpy="0 0 0"/>
      <geometry><box size="0.01 0.5 1.0"/></geometry>
    </collision>
  </link>
  <joint name="door_hinge" type="revolute">
    <parent link="lever_cupboard"/>
    <child link="lever_door"/>
    <origin xyz="0 -0.25 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1.0"/>
    <limit lower="0" upper="1.9198621771937625" effort="100" velocity="2"/>
  </joint>
  <link name="lever_door">
    <collision>
      <origin xyz="0.01 0.25 0.5" rpy="0 0 0"/>
      <geometry><box size="0.02 0.5 1.0"/></geometry>
    </collision>
  </link>
  <joint name="door_lever" type="revolute">
    <parent link="lever_door"/>
    <child link="lever"/>
    <origin xyz="0.02 0.42 0.55" rpy="0 0 0"/>
    <axis xyz="1.0 0 0"/>
    <limit lower="0" upper="0.8" effort="100" velocity="2"/>
  </joint>
  <link name="lever">
    <collision>
      <origin xyz="0.0475 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.012" length="0.095"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.088 -0.060000000000000005 0" rpy="0 0 0"/>
      <geometry><box size="0.014 0.14 0.045"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.037 -0.060000000000000005 0" rpy="0 0 0"/>
      <geometry><box size="0.014 0.14 0.045"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.0625 -0.11750000000000001 0" rpy="0 0 0"/>
      <geometry><box size="0.037000000000000005 0.025 0.033"/></geometry>
    </collision>
  </link>
</robot>
