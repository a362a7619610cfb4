<?xml version="1.0"?>
<!-- euroc_rig: sensor rig kinematics written by dvio::WriteUrdf from EuRoC mav0/{imu0,cam0,cam1}/sensor.yaml T_BS.
     Frames: body (EuRoC's B), imu0 (IMU), one link per camera; joint origins are T_parent_child. -->
<robot name="euroc_rig">
  <link name="body"/>
  <link name="imu0"/>
  <link name="cam0"/>
  <link name="cam1"/>
  <joint name="body_to_imu0" type="fixed">
    <parent link="body"/>
    <child link="imu0"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
  </joint>
  <joint name="imu0_to_cam0" type="fixed">
    <parent link="imu0"/>
    <child link="cam0"/>
    <origin xyz="-0.021640145497499999 -0.064676986768000003 0.0098107305894900004" rpy="0.0037574454799645155 0.025777291303320616 1.5559252954916416"/>
  </joint>
  <joint name="imu0_to_cam1" type="fixed">
    <parent link="imu0"/>
    <child link="cam1"/>
    <origin xyz="-0.0198435579556 0.045368942502399999 0.0078621244703800004" rpy="0.017907313396928026 0.025392529572033175 1.5582366807216526"/>
  </joint>
</robot>
