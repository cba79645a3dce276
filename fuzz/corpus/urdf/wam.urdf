<?xml version="1.0"?>
<!-- Barrett WAM 7-DOF + BH-280 hand. Z up; base link 0.346 below the shoulder, shoulder frame from the anchor table; tip link bh_grasp: palm centre, z out of the palm -->
<robot name="wam">
  <link name="wam_pedestal">
    <collision>
      <origin xyz="0.17 0.14 0.37" rpy="0 0 0"/>
      <geometry><box size="0.4 0.4 0.74"/></geometry>
    </collision>
  </link>
  <joint name="wam_pedestal_joint" type="fixed">
    <parent link="wam_pedestal"/>
    <child link="wam_base"/>
    <origin xyz="0 0 0.75" rpy="0 0 0"/>
  </joint>
  <link name="wam_base">
    <collision>
      <origin xyz="0.16999999999999998 0.14 0.1" rpy="0 0 0"/>
      <geometry><box size="0.3 0.3 0.2"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.22 0.14 0.26" rpy="0 0 0"/>
      <geometry><cylinder radius="0.11" length="0.12"/></geometry>
    </collision>
  </link>
  <joint name="wam_joint1" type="revolute">
    <parent link="wam_base"/>
    <child link="wam_link1"/>
    <origin xyz="0.22 0.14 0.346" rpy="0 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-2.6179938779914944" upper="2.6179938779914944" effort="100" velocity="2"/>
  </joint>
  <link name="wam_link1">
    <collision>
      <origin xyz="0 0 -0.07" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.1"/></geometry>
    </collision>
  </link>
  <joint name="wam_joint2" type="revolute">
    <parent link="wam_link1"/>
    <child link="wam_link2"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1.0 0"/>
    <limit lower="-1.9722220547535925" upper="1.9722220547535925" effort="100" velocity="2"/>
  </joint>
  <link name="wam_link2">
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.1"/></geometry>
    </collision>
  </link>
  <joint name="wam_joint3" type="revolute">
    <parent link="wam_link2"/>
    <child link="wam_link3"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-2.7401669256310974" upper="2.7401669256310974" effort="100" velocity="2"/>
  </joint>
  <link name="wam_link3">
    <collision>
      <origin xyz="0.0225 0 0.28500000000000003" rpy="0 0.1355277139855003 0"/>
      <geometry><cylinder radius="0.055" length="0.33305404966761776"/></geometry>
    </collision>
  </link>
  <joint name="wam_joint4" type="revolute">
    <parent link="wam_link3"/>
    <child link="wam_link4"/>
    <origin xyz="0.045 0 0.55" rpy="0 0 0"/>
    <axis xyz="0 1.0 0"/>
    <limit lower="-0.8726646259971648" upper="3.141592653589793" effort="100" velocity="2"/>
  </joint>
  <link name="wam_link4">
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.055"/></geometry>
    </collision>
  </link>
  <joint name="wam_joint5" type="revolute">
    <parent link="wam_link4"/>
    <child link="wam_link5"/>
    <origin xyz="-0.045 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-4.799655442984406" upper="1.3089969389957472" effort="100" velocity="2"/>
  </joint>
  <link name="wam_link5">
    <collision>
      <origin xyz="0 0 0.175" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.13"/></geometry>
    </collision>
  </link>
  <joint name="wam_joint6" type="revolute">
    <parent link="wam_link5"/>
    <child link="wam_link6"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/>
    <axis xyz="0 1.0 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="100" velocity="2"/>
  </joint>
  <link name="wam_link6">
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
  </link>
  <joint name="wam_joint7" type="revolute">
    <parent link="wam_link6"/>
    <child link="wam_link7"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-3.001966313430247" upper="3.001966313430247" effort="100" velocity="2"/>
  </joint>
  <link name="wam_link7">
    <collision>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.06"/></geometry>
    </collision>
  </link>
  <joint name="bh_mount" type="fixed">
    <parent link="wam_link7"/>
    <child link="bh_grasp"/>
    <origin xyz="0 0 0.1515" rpy="0 0 0"/>
  </joint>
  <link name="bh_grasp">
    <collision>
      <origin xyz="0 0 -0.045" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.08"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <geometry><box size="0.12 0.06 0.02"/></geometry>
    </collision>
  </link>
  <joint name="bh_spread1" type="revolute">
    <parent link="bh_grasp"/>
    <child link="bh_finger1_base"/>
    <origin xyz="0 0.025 0" rpy="0 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="0" upper="3.141592653589793" effort="100" velocity="2"/>
  </joint>
  <link name="bh_finger1_base">
  </link>
  <joint name="bh_finger1_joint" type="revolute">
    <parent link="bh_finger1_base"/>
    <child link="bh_finger1_proximal"/>
    <origin xyz="0.05 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1.0 0"/>
    <limit lower="0" upper="2.443460952792061" effort="100" velocity="2"/>
  </joint>
  <link name="bh_finger1_proximal">
    <collision>
      <origin xyz="0 0 0.035" rpy="0 0 0"/>
      <geometry><box size="0.012 0.016 0.07"/></geometry>
    </collision>
  </link>
  <joint name="bh_finger1_distal_joint" type="revolute">
    <parent link="bh_finger1_proximal"/>
    <child link="bh_finger1_distal"/>
    <origin xyz="0 0 0.07" rpy="0 0 0"/>
    <axis xyz="0 -1.0 0"/>
    <limit lower="0" upper="2.443460952792061" effort="100" velocity="2"/>
    <mimic joint="bh_finger1_joint" multiplier="0.3333" offset="0.8727"/>
  </joint>
  <link name="bh_finger1_distal">
    <collision>
      <origin xyz="0 0 0.028" rpy="0 0 0"/>
      <geometry><box size="0.012 0.016 0.056"/></geometry>
    </collision>
  </link>
  <joint name="bh_spread2" type="revolute">
    <parent link="bh_grasp"/>
    <child link="bh_finger2_base"/>
    <origin xyz="0 -0.025 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1.0"/>
    <limit lower="0" upper="3.141592653589793" effort="100" velocity="2"/>
    <mimic joint="bh_spread1" multiplier="1.0" offset="0"/>
  </joint>
  <link name="bh_finger2_base">
  </link>
  <joint name="bh_finger2_joint" type="revolute">
    <parent link="bh_finger2_base"/>
    <child link="bh_finger2_proximal"/>
    <origin xyz="0.05 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1.0 0"/>
    <limit lower="0" upper="2.443460952792061" effort="100" velocity="2"/>
  </joint>
  <link name="bh_finger2_proximal">
    <collision>
      <origin xyz="0 0 0.035" rpy="0 0 0"/>
      <geometry><box size="0.012 0.016 0.07"/></geometry>
    </collision>
  </link>
  <joint name="bh_finger2_distal_joint" type="revolute">
    <parent link="bh_finger2_proximal"/>
    <child link="bh_finger2_distal"/>
    <origin xyz="0 0 0.07" rpy="0 0 0"/>
    <axis xyz="0 -1.0 0"/>
    <limit lower="0" upper="2.443460952792061" effort="100" velocity="2"/>
    <mimic joint="bh_finger2_joint" multiplier="0.3333" offset="0.8727"/>
  </joint>
  <link name="bh_finger2_distal">
    <collision>
      <origin xyz="0 0 0.028" rpy="0 0 0"/>
      <geometry><box size="0.012 0.016 0.056"/></geometry>
    </collision>
  </link>
  <joint name="bh_finger3_joint" type="revolute">
    <parent link="bh_grasp"/>
    <child link="bh_finger3_proximal"/>
    <origin xyz="-0.05 0 0" rpy="0 0 0"/>
    <axis xyz="0 1.0 0"/>
    <limit lower="0" upper="2.443460952792061" effort="100" velocity="2"/>
  </joint>
  <link name="bh_finger3_proximal">
    <collision>
      <origin xyz="0 0 0.035" rpy="0 0 0"/>
      <geometry><box size="0.012 0.016 0.07"/></geometry>
    </collision>
  </link>
  <joint name="bh_finger3_distal_joint" type="revolute">
    <parent link="bh_finger3_proximal"/>
    <child link="bh_finger3_distal"/>
    <origin xyz="0 0 0.07" rpy="0 0 0"/>
    <axis xyz="0 1.0 0"/>
    <limit lower="0" upper="2.443460952792061" effort="100" velocity="2"/>
    <mimic joint="bh_finger3_joint" multiplier="0.3333" offset="0.8727"/>
  </joint>
  <link name="bh_finger3_distal">
    <collision>
      <origin xyz="0 0 0.028" rpy="0 0 0"/>
      <geometry><box size="0.012 0.016 0.056"/></geometry>
    </collision>
  </link>
</robot>
