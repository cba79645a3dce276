<?xml version="1.0"?>
<!-- Manus (Exact Dynamics) 6-DOF assistive arm on a wheelchair. Reference Y-up wheelchair frame mapped to Z-up by (x,y,z)=(z,x,y)_yup; the wheelchair frame sits 0.62 m above the floor -->
<robot name="manus">
  <link name="wheelchair">
    <collision>
      <origin xyz="-0.08290000000000003 0.4654 0.35" rpy="0 0 0"/>
      <geometry><box size="0.75 0.6 0.45"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.4529 0.4654 0.85" rpy="0 0 0"/>
      <geometry><box size="0.12 0.6 0.6"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.4671 0.0454 0.2112" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.3224"/></geometry>
    </collision>
  </link>
  <joint name="manus_joint0" type="revolute">
    <parent link="wheelchair"/>
    <child link="manus_link0"/>
    <origin xyz="0.4671 0.0454 0.4724" rpy="0 0 0"/>
    <axis xyz="0 0 -1.0"/>
    <limit lower="-3.12413936106985" upper="3.12413936106985" effort="100" velocity="2"/>
  </joint>
  <link name="manus_link0">
    <collision>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.5"/></geometry>
    </collision>
  </link>
  <joint name="manus_joint1" type="revolute">
    <parent link="manus_link0"/>
    <child link="manus_link1"/>
    <origin xyz="0 -0.1301 0.45" rpy="0 0 0"/>
    <axis xyz="0 -1.0 0"/>
    <limit lower="-3.12413936106985" upper="3.12413936106985" effort="100" velocity="2"/>
  </joint>
  <link name="manus_link1">
    <collision>
      <origin xyz="0.2025 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.045" length="0.405"/></geometry>
    </collision>
  </link>
  <joint name="manus_joint2" type="revolute">
    <parent link="manus_link1"/>
    <child link="manus_link2"/>
    <origin xyz="0.40499999999999997 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1.0 0"/>
    <limit lower="-3.12413936106985" upper="3.12413936106985" effort="100" velocity="2"/>
  </joint>
  <link name="manus_link2">
    <collision>
      <origin xyz="0.088 0.015 0" rpy="0 1.5707963267948966 0.16883190201112075"/>
      <geometry><cylinder radius="0.04" length="0.17853851125177445"/></geometry>
    </collision>
  </link>
  <joint name="manus_joint3" type="revolute">
    <parent link="manus_link2"/>
    <child link="manus_link3"/>
    <origin xyz="0.17600000000000005 0.03 0" rpy="0 0 0"/>
    <axis xyz="-1.0 0 0"/>
    <limit lower="-3.12413936106985" upper="3.12413936106985" effort="100" velocity="2"/>
  </joint>
  <link name="manus_link3">
    <collision>
      <origin xyz="0.0925 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.035" length="0.125"/></geometry>
    </collision>
  </link>
  <joint name="manus_joint4" type="revolute">
    <parent link="manus_link3"/>
    <child link="manus_link4"/>
    <origin xyz="0.15500000000000003 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="0" upper="2.0943951023931953" effort="100" velocity="2"/>
  </joint>
  <link name="manus_link4">
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
  </link>
  <joint name="manus_joint5" type="revolute">
    <parent link="manus_link4"/>
    <child link="manus_link5"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="-1.0 0 0"/>
    <limit lower="-3.12413936106985" upper="3.12413936106985" effort="100" velocity="2"/>
  </joint>
  <link name="manus_link5">
    <collision>
      <origin xyz="0.03 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03" length="0.06"/></geometry>
    </collision>
  </link>
  <joint name="manus_grasp_joint" type="fixed">
    <parent link="manus_link5"/>
    <child link="manus_grasp"/>
    <origin xyz="0.106 0 0" rpy="3.141592653589793 -1.5707963267948966 0"/>
  </joint>
  <link name="manus_grasp">
    <collision>
      <origin xyz="0 0 -0.059" rpy="0 0 0"/>
      <geometry><box size="0.0812 0.03 0.03"/></geometry>
    </collision>
  </link>
  <joint name="manus_finger_left_joint" type="revolute">
    <parent link="manus_grasp"/>
    <child link="manus_finger_left"/>
    <origin xyz="0.0286 0 -0.044" rpy="0 0 0"/>
    <axis xyz="0 -1.0 0"/>
    <limit lower="-0.7853981633974483" upper="0.10471975511965978" effort="100" velocity="2"/>
  </joint>
  <link name="manus_finger_left">
    <collision>
      <origin xyz="0 0 0.034" rpy="0 0 0"/>
      <geometry><box size="0.012 0.02 0.068"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.013300000000000001 0 0.062000000000000006" rpy="0 0 0"/>
      <geometry><box size="0.014600000000000002 0.02 0.012"/></geometry>
    </collision>
  </link>
  <joint name="manus_finger_right_joint" type="revolute">
    <parent link="manus_grasp"/>
    <child link="manus_finger_right"/>
    <origin xyz="-0.0286 0 -0.044" rpy="0 0 0"/>
    <axis xyz="0 1.0 0"/>
    <limit lower="-0.7853981633974483" upper="0.10471975511965978" effort="100" velocity="2"/>
    <mimic joint="manus_finger_left_joint" multiplier="1.0" offset="0"/>
  </joint>
  <link name="manus_finger_right">
    <collision>
      <origin xyz="0 0 0.034" rpy="0 0 0"/>
      <geometry><box size="0.012 0.02 0.068"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.013300000000000001 0 0.062000000000000006" rpy="0 0 0"/>
      <geometry><box size="0.014600000000000002 0.02 0.012"/></geometry>
    </collision>
  </link>
</robot>
