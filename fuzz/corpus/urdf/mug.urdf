<?xml version="1.0"?>
<!-- A tall mug whose handle is a vertical bar the Barrett hand cages as it cages a cabinet
     handle. Frame: the handle bar's centre; x out of the handle (away from the body), y
     along the bar (up when the mug stands), z = x cross y. The body stands 3 cm behind the
     bar's axis (as a cabinet door stands behind its handle). -->
<robot name="mug">
  <link name="mug">
    <!-- Body: radius 3.5 cm, 12 cm tall, axis 6.5 cm behind the bar, along y. -->
    <collision>
      <origin xyz="-0.065 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.035" length="0.12"/></geometry>
    </collision>
    <!-- Handle bar: radius 8 mm, 10 cm long. -->
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.008" length="0.10"/></geometry>
    </collision>
    <!-- The two arms joining the bar's ends to the body. -->
    <collision>
      <origin xyz="-0.017 0.046 0" rpy="0 0 0"/>
      <geometry><box size="0.034 0.008 0.012"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.017 -0.046 0" rpy="0 0 0"/>
      <geometry><box size="0.034 0.008 0.012"/></geometry>
    </collision>
  </link>
</robot>
