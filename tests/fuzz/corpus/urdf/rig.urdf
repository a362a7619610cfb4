<?xml version="1.0"?>
<robot name="euroc_rig">
  <link name="body"/>
  <link name="cam0"/>
  <link name="imu0"/>
  <joint name="body_to_cam0" type="fixed">
    <parent link="body"/>
    <child link="cam0"/>
    <origin xyz="-0.0216 -0.0647 0.0098" rpy="1.5 0.01 1.55"/>
  </joint>
  <joint name="body_to_imu0" type="fixed">
    <parent link="body"/>
    <child link="imu0"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
</robot>
