<?xml version="1.0"?>
<!-- Puma 560, standard DH (a2 .4318, a3 .0203, d3 .15, d4 .4318), Z up, base on the floor; claw grasp frame 0.175 past the wrist centre -->
<robot name="puma560">
  <link name="puma_base">
    <collision>
      <origin xyz="0 0 0.2702" rpy="0 0 0"/>
      <geometry><cylinder radius="0.11" length="0.5404"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <geometry><cylinder radius="0.2" length="0.02"/></geometry>
    </collision>
  </link>
  <joint name="puma_joint1" type="revolute">
    <parent link="puma_base"/>
    <child link="puma_link1"/>
    <origin xyz="0 0 0.6604" rpy="0 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-2.792526803190927" upper="2.792526803190927" effort="100" velocity="2"/>
  </joint>
  <link name="puma_link1">
    <collision>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <geometry><cylinder radius="0.095" length="0.18"/></geometry>
    </collision>
  </link>
  <joint name="puma_joint2" type="revolute">
    <parent link="puma_link1"/>
    <child link="puma_link2"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-0.7853981633974483" upper="3.9269908169872414" effort="100" velocity="2"/>
  </joint>
  <link name="puma_link2">
    <collision>
      <origin xyz="0.2159 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.07" length="0.4318"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.07" rpy="0 0 0"/>
      <geometry><cylinder radius="0.085" length="0.2"/></geometry>
    </collision>
  </link>
  <joint name="puma_joint3" type="revolute">
    <parent link="puma_link2"/>
    <child link="puma_link3"/>
    <origin xyz="0.4318 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-3.9269908169872414" upper="0.7853981633974483" effort="100" velocity="2"/>
  </joint>
  <link name="puma_link3">
    <collision>
      <origin xyz="0.01015 0 0.095" rpy="0 0.18249222707604323 0"/>
      <geometry><cylinder radius="0.065" length="0.11185745393133172"/></geometry>
    </collision>
  </link>
  <joint name="puma_joint4" type="revolute">
    <parent link="puma_link3"/>
    <child link="puma_link4"/>
    <origin xyz="0.0203 0 0.15" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-1.9198621771937625" upper="2.9670597283903604" effort="100" velocity="2"/>
  </joint>
  <link name="puma_link4">
    <collision>
      <origin xyz="0 0 0.2159" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.3118"/></geometry>
    </collision>
  </link>
  <joint name="puma_joint5" type="revolute">
    <parent link="puma_link4"/>
    <child link="puma_link5"/>
    <origin xyz="0 0 0.4318" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-1.7453292519943295" upper="1.7453292519943295" effort="100" velocity="2"/>
  </joint>
  <link name="puma_link5">
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
  </link>
  <joint name="puma_joint6" type="revolute">
    <parent link="puma_link5"/>
    <child link="puma_link6"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-4.642575810304916" upper="4.642575810304916" effort="100" velocity="2"/>
  </joint>
  <link name="puma_link6">
    <collision>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.05"/></geometry>
    </collision>
  </link>
  <joint name="claw_grasp_joint" type="fixed">
    <parent link="puma_link6"/>
    <child link="claw_grasp"/>
    <origin xyz="0 0 0.175" rpy="0 0 0"/>
  </joint>
  <link name="claw_grasp">
    <collision>
      <origin xyz="0 0 -0.037" rpy="0 0 0"/>
      <geometry><box size="0.08 0.04 0.03"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 -0.07499999999999998" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.1"/></geometry>
    </collision>
  </link>
  <joint name="claw_finger_left_joint" type="revolute">
    <parent link="claw_grasp"/>
    <child link="claw_finger_left"/>
    <origin xyz="0.028 0 -0.022" rpy="0 0 0"/>
    <axis xyz="0 -1.0 0"/>
    <limit lower="-0.7853981633974483" upper="0.10471975511965978" effort="100" velocity="2"/>
  </joint>
  <link name="claw_finger_left">
    <collision>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <geometry><box size="0.012 0.03 0.05"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.013 0 0.044000000000000004" rpy="0 0 0"/>
      <geometry><box size="0.013999999999999999 0.03 0.012"/></geometry>
    </collision>
  </link>
  <joint name="claw_finger_right_joint" type="revolute">
    <parent link="claw_grasp"/>
    <child link="claw_finger_right"/>
    <origin xyz="-0.028 0 -0.022" rpy="0 0 0"/>
    <axis xyz="0 1.0 0"/>
    <limit lower="-0.7853981633974483" upper="0.10471975511965978" effort="100" velocity="2"/>
    <mimic joint="claw_finger_left_joint" multiplier="1.0" offset="0"/>
  </joint>
  <link name="claw_finger_right">
    <collision>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <geometry><box size="0.012 0.03 0.05"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.013 0 0.044000000000000004" rpy="0 0 0"/>
      <geometry><box size="0.013999999999999999 0.03 0.012"/></geometry>
    </collision>
  </link>
</robot>
