<?xml version="1.0"?>
<robot name="campo_santos_biped_planar">
  <link name="world" />
  <link name="planar_x">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0" />
      <mass value="0.001" />
      <inertia ixx="1e-06" ixy="0" ixz="0" iyy="1e-06" iyz="0" izz="1e-06" />
    </inertial>
  </link>
  <link name="planar_z">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0" />
      <mass value="0.001" />
      <inertia ixx="1e-06" ixy="0" ixz="0" iyy="1e-06" iyz="0" izz="1e-06" />
    </inertial>
  </link>
  <joint name="planar_slide_x" type="prismatic">
    <parent link="world" />
    <child link="planar_x" />
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0" />
    <axis xyz="1.0 0.0 0.0" />
    <limit lower="-1000.0" upper="1000.0" effort="0.0" velocity="1000.0" />
  </joint>
  <joint name="planar_slide_z" type="prismatic">
    <parent link="planar_x" />
    <child link="planar_z" />
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0" />
    <axis xyz="0.0 0.0 1.0" />
    <limit lower="-1000.0" upper="1000.0" effort="0.0" velocity="1000.0" />
  </joint>
  <joint name="planar_pitch" type="continuous">
    <parent link="planar_z" />
    <child link="pelvis" />
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0" />
    <axis xyz="0.0 1.0 0.0" />
  </joint>
  <link name="pelvis">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0" />
      <mass value="6.0" />
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.025" iyz="0" izz="0.065" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0" />
      <geometry>
        <box size="0.2 0.3 0.1" />
      </geometry>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0" />
      <geometry>
        <box size="0.2 0.3 0.1" />
      </geometry>
    </collision>
  </link>
  <link name="left_thigh">
    <inertial>
      <origin xyz="0.0 0.0 -0.2" rpy="0 0 0" />
      <mass value="2.56" />
      <inertia ixx="0.035498666667" ixy="0" ixz="0" iyy="0.035498666667" iyz="0" izz="0.002730666667" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 -0.2" rpy="0 0 0" />
      <geometry>
        <box size="0.08 0.08 0.4" />
      </geometry>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 -0.2" rpy="0 0 0" />
      <geometry>
        <box size="0.08 0.08 0.4" />
      </geometry>
    </collision>
  </link>
  <link name="left_shank">
    <inertial>
      <origin xyz="0.0 0.0 -0.2" rpy="0 0 0" />
      <mass value="1.44" />
      <inertia ixx="0.019632" ixy="0" ixz="0" iyy="0.019632" iyz="0" izz="0.000864" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 -0.2" rpy="0 0 0" />
      <geometry>
        <box size="0.06 0.06 0.4" />
      </geometry>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 -0.2" rpy="0 0 0" />
      <geometry>
        <box size="0.06 0.06 0.4" />
      </geometry>
    </collision>
  </link>
  <link name="left_foot">
    <inertial>
      <origin xyz="0.05 0.0 -0.03" rpy="0 0 0" />
      <mass value="0.96" />
      <inertia ixx="0.000928" ixy="0" ixz="0" iyy="0.004736" iyz="0" izz="0.005408" />
    </inertial>
    <visual>
      <origin xyz="0.05 0.0 -0.03" rpy="0 0 0" />
      <geometry>
        <box size="0.24 0.1 0.04" />
      </geometry>
    </visual>
    <collision>
      <origin xyz="0.05 0.0 -0.03" rpy="0 0 0" />
      <geometry>
        <box size="0.24 0.1 0.04" />
      </geometry>
    </collision>
  </link>
  <joint name="left_hip" type="revolute">
    <parent link="pelvis" />
    <child link="left_thigh" />
    <origin xyz="0.0 0.1 -0.05" rpy="0 0 0" />
    <axis xyz="0.0 -1.0 0.0" />
    <limit lower="-0.523598775598" upper="2.356194490192" effort="80.0" velocity="10.0" />
  </joint>
  <joint name="left_knee" type="revolute">
    <parent link="left_thigh" />
    <child link="left_shank" />
    <origin xyz="0.0 0.0 -0.4" rpy="0 0 0" />
    <axis xyz="0.0 -1.0 0.0" />
    <limit lower="-2.356194490192" upper="0.0" effort="80.0" velocity="10.0" />
  </joint>
  <joint name="left_ankle" type="revolute">
    <parent link="left_shank" />
    <child link="left_foot" />
    <origin xyz="0.0 0.0 -0.4" rpy="0 0 0" />
    <axis xyz="0.0 -1.0 0.0" />
    <limit lower="-0.785398163397" upper="0.0" effort="40.0" velocity="10.0" />
  </joint>
  <link name="right_thigh">
    <inertial>
      <origin xyz="0.0 0.0 -0.2" rpy="0 0 0" />
      <mass value="2.56" />
      <inertia ixx="0.035498666667" ixy="0" ixz="0" iyy="0.035498666667" iyz="0" izz="0.002730666667" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 -0.2" rpy="0 0 0" />
      <geometry>
        <box size="0.08 0.08 0.4" />
      </geometry>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 -0.2" rpy="0 0 0" />
      <geometry>
        <box size="0.08 0.08 0.4" />
      </geometry>
    </collision>
  </link>
  <link name="right_shank">
    <inertial>
      <origin xyz="0.0 0.0 -0.2" rpy="0 0 0" />
      <mass value="1.44" />
      <inertia ixx="0.019632" ixy="0" ixz="0" iyy="0.019632" iyz="0" izz="0.000864" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 -0.2" rpy="0 0 0" />
      <geometry>
        <box size="0.06 0.06 0.4" />
      </geometry>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 -0.2" rpy="0 0 0" />
      <geometry>
        <box size="0.06 0.06 0.4" />
      </geometry>
    </collision>
  </link>
  <link name="right_foot">
    <inertial>
      <origin xyz="0.05 0.0 -0.03" rpy="0 0 0" />
      <mass value="0.96" />
      <inertia ixx="0.000928" ixy="0" ixz="0" iyy="0.004736" iyz="0" izz="0.005408" />
    </inertial>
    <visual>
      <origin xyz="0.05 0.0 -0.03" rpy="0 0 0" />
      <geometry>
        <box size="0.24 0.1 0.04" />
      </geometry>
    </visual>
    <collision>
      <origin xyz="0.05 0.0 -0.03" rpy="0 0 0" />
      <geometry>
        <box size="0.24 0.1 0.04" />
      </geometry>
    </collision>
  </link>
  <joint name="right_hip" type="revolute">
    <parent link="pelvis" />
    <child link="right_thigh" />
    <origin xyz="0.0 -0.1 -0.05" rpy="0 0 0" />
    <axis xyz="0.0 -1.0 0.0" />
    <limit lower="-0.523598775598" upper="2.356194490192" effort="80.0" velocity="10.0" />
  </joint>
  <joint name="right_knee" type="revolute">
    <parent link="right_thigh" />
    <child link="right_shank" />
    <origin xyz="0.0 0.0 -0.4" rpy="0 0 0" />
    <axis xyz="0.0 -1.0 0.0" />
    <limit lower="-2.356194490192" upper="0.0" effort="80.0" velocity="10.0" />
  </joint>
  <joint name="right_ankle" type="revolute">
    <parent link="right_shank" />
    <child link="right_foot" />
    <origin xyz="0.0 0.0 -0.4" rpy="0 0 0" />
    <axis xyz="0.0 -1.0 0.0" />
    <limit lower="-0.785398163397" upper="0.0" effort="40.0" velocity="10.0" />
  </joint>
</robot>
