<?xml version="1.0"?>
<!-- Franka Panda, published modified DH, Z up, base on the floor; gripper TCP 0.1034 past the flange, tip link panda_grasp (z approach, x across the fingers) -->
<robot name="panda">
  <link name="panda_link0">
    <collision>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.2"/></geometry>
    </collision>
  </link>
  <joint name="panda_joint1" type="revolute">
    <parent link="panda_link0"/>
    <child link="panda_link1"/>
    <origin xyz="0 0 0.333" rpy="0 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-2.8973" upper="2.8973" effort="100" velocity="2"/>
  </joint>
  <link name="panda_link1">
    <collision>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.2"/></geometry>
    </collision>
  </link>
  <joint name="panda_joint2" type="revolute">
    <parent link="panda_link1"/>
    <child link="panda_link2"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-1.7628" upper="1.7628" effort="100" velocity="2"/>
  </joint>
  <link name="panda_link2">
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.075" length="0.15"/></geometry>
    </collision>
  </link>
  <joint name="panda_joint3" type="revolute">
    <parent link="panda_link2"/>
    <child link="panda_link3"/>
    <origin xyz="0 -0.316 1.934941942652818e-17" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-2.8973" upper="2.8973" effort="100" velocity="2"/>
  </joint>
  <link name="panda_link3">
    <collision>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.2"/></geometry>
    </collision>
  </link>
  <joint name="panda_joint4" type="revolute">
    <parent link="panda_link3"/>
    <child link="panda_link4"/>
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-3.0718" upper="-0.0698" effort="100" velocity="2"/>
  </joint>
  <link name="panda_link4">
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.065" length="0.15"/></geometry>
    </collision>
  </link>
  <joint name="panda_joint5" type="revolute">
    <parent link="panda_link4"/>
    <child link="panda_link5"/>
    <origin xyz="-0.0825 0.384 2.3513218543629182e-17" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-2.8973" upper="2.8973" effort="100" velocity="2"/>
  </joint>
  <link name="panda_link5">
    <collision>
      <origin xyz="0 0 -0.13" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.22"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0.08 -0.02" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.1"/></geometry>
    </collision>
  </link>
  <joint name="panda_joint6" type="revolute">
    <parent link="panda_link5"/>
    <child link="panda_link6"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-0.0175" upper="3.7525" effort="100" velocity="2"/>
  </joint>
  <link name="panda_link6">
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.055" length="0.12"/></geometry>
    </collision>
  </link>
  <joint name="panda_joint7" type="revolute">
    <parent link="panda_link6"/>
    <child link="panda_link7"/>
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-2.8973" upper="2.8973" effort="100" velocity="2"/>
  </joint>
  <link name="panda_link7">
    <collision>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.06"/></geometry>
    </collision>
  </link>
  <joint name="panda_flange_joint" type="fixed">
    <parent link="panda_link7"/>
    <child link="panda_hand"/>
    <origin xyz="0 0 0.107" rpy="0 0 -0.7853981633974483"/>
  </joint>
  <link name="panda_hand">
    <collision>
      <origin xyz="0 0 0.035" rpy="0 0 0"/>
      <geometry><box size="0.06 0.2 0.065"/></geometry>
    </collision>
  </link>
  <joint name="panda_grasp_joint" type="fixed">
    <parent link="panda_hand"/>
    <child link="panda_grasp"/>
    <origin xyz="0 0 0.1034" rpy="0 0 1.5707963267948966"/>
  </joint>
  <link name="panda_grasp">
  </link>
  <joint name="panda_finger_joint1" type="prismatic">
    <parent link="panda_hand"/>
    <child link="panda_finger1"/>
    <origin xyz="0 0 0.0584" rpy="0 0 0"/>
    <axis xyz="0 1.0 0"/>
    <limit lower="0" upper="0.04" effort="100" velocity="2"/>
  </joint>
  <link name="panda_finger1">
    <collision>
      <origin xyz="0 0.006 0.027" rpy="0 0 0"/>
      <geometry><box size="0.02 0.012 0.05"/></geometry>
    </collision>
  </link>
  <joint name="panda_finger_joint2" type="prismatic">
    <parent link="panda_hand"/>
    <child link="panda_finger2"/>
    <origin xyz="0 0 0.0584" rpy="0 0 0"/>
    <axis xyz="0 -1.0 0"/>
    <limit lower="0" upper="0.04" effort="100" velocity="2"/>
    <mimic joint="panda_finger_joint1" multiplier="1.0" offset="0"/>
  </joint>
  <link name="panda_finger2">
    <collision>
      <origin xyz="0 -0.006 0.027" rpy="0 0 0"/>
      <geometry><box size="0.02 0.012 0.05"/></geometry>
    </collision>
  </link>
</robot>
