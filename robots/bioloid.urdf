<?xml version="1.0"?>
<!--
  bioloid: the Robotis Bioloid Premium/Comprehensive humanoid ("Type A"), 18 AX-12 servos, for rnnc.

  Sources (robots.md §2):
  - Geometry: the typea.xacro / std_parts.xacro model of jsweaffordjr/bioloidsim
    (catkin_ws/src/typea_description), robots.md §2.2: hip twist joints at (0, ±0.0385, -0.0655)
    in the torso frame (hips 0.077 m apart), hip roll 0.050 below the twist, hip pitch at the roll,
    knee 0.075 below and 0.0145 ahead of the hip, ankle 0.071 below and 0.0145 behind the knee
    (thigh 0.0764 m, like bkop's 76.4 mm; shank 0.0725 m), ankle roll at the ankle pitch, sole box
    0.101 x 0.061 x 0.009 centred 0.0277 below the ankle, shoulder pitch (swing) joints at
    y = ±0.032, elbow 0.0675 from the shoulder-lateral joint. The xacro's link frames are rotated;
    here they are all aligned with the torso (rpy = 0) and the offsets are expressed in it. That
    the knee offset points forwards is our reading of the xacro (UNVERIFIED).
  - Servo: the AX-12/AX-12A e-manual (ROBOTIS-GIT/emanual docs/en/dxl/ax/ax-12a.md), robots.md §2.1:
    stall torque 1.5 N·m, no-load speed 59 rpm = 6.2 rad/s, 1024 positions over 300°, compliance
    margin 1 count, 54.6 g.
  - Masses: no ROBOTIS page gives the Type A's total mass; robots.md §2.2 estimates 1.5–2 kg and
    ~0.35–0.40 m (UNVERIFIED) and finds the ROBOTIS-style inertials in typea.xacro (≈2.9 kg) too high.
    The masses below are a bottom-up estimate, UNVERIFIED: 54.6 g per AX-12A on the link that
    carries its body (as the xacro places the motor visuals), plus brackets, totalling 1.700 kg.
    Centres of mass at the centres of the collision boxes and box inertias: estimates.
  Height: 0.0342 + 0.071 + 0.075 + 0.050 + 0.0655 + 0.057 = 0.353 m from sole to head top.
  Axes (rnnc convention, the same for left and right): yaw about +z, roll about +x, pitch, knee and
  elbow about +y; the xacro's mirrored, rotated axes are mapped onto these by the meaning of each
  range (flexion, extension), see the joints.
  Frames: z up, x forward, y left; every link frame sits at its joint, all rpy = 0.
-->
<robot name="bioloid" xmlns:rnnc="https://rnnc.dev/urdf">

  <rnnc:provenance>
    Robotis Bioloid Premium (Type A humanoid): 18 AX-12 servos, 6 per leg and 3 per arm.
    Geometry from jsweaffordjr/bioloidsim typea.xacro (hips 0.077 m apart, thigh 0.076 m,
    shank 0.072 m, sole 0.101 x 0.061 m). Servo figures from the AX-12A e-manual: 1.5 N·m stall
    torque, 6.2 rad/s, 300°/1023 per step, a one-step compliance margin. No source gives the
    total mass: 1.7 kg here is a bottom-up estimate (18 x 54.6 g servos, controller, battery,
    brackets), unverified, as are the centres of mass and inertias. Pads and IMU placement are
    rnnc's.
  </rnnc:provenance>

  <!-- ================================================================== torso (root) -->

  <!-- Root link: chest frame, controller, battery, head and the 4 servos mounted in it (shoulder
       swing IDs 1/2, hip twist IDs 7/8: 4 x 54.6 g). Mass = 1.700 kg minus the limbs = 0.5316 kg
       (estimate, UNVERIFIED). Centre of mass a little behind and below the shoulders (the CM-5/CM-530
       controller and battery sit on the back: estimate); inertia of a 0.09 x 0.103 x 0.11 box. -->
  <link name="torso">
    <inertial>
      <origin xyz="-0.01 0 -0.02" rpy="0 0 0"/>
      <mass value="0.5316"/>
      <inertia ixx="0.001006" iyy="0.0008949" izz="0.0008288" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- The xacro's torso_collision_top, torso_collision_bottom and head_collision boxes. -->
    <collision>
      <origin xyz="-0.019 0 -0.015" rpy="0 0 0"/>
      <geometry><box size="0.0905 0.103 0.0635"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.00625 0 -0.0648" rpy="0 0 0"/>
      <geometry><box size="0.065 0.099 0.043"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.0122 0 0.035" rpy="0 0 0"/>
      <geometry><box size="0.054 0.033 0.044"/></geometry>
    </collision>
  </link>

  <!-- The gyro/IMU: the xacro's imu_link, 0.05 above the torso frame. -->
  <rnnc:imu name="torso" link="torso"><origin xyz="0 0 0.05" rpy="0 0 0"/></rnnc:imu>

  <!-- AX-12 limits on every joint: effort 1.5 N·m (stall torque at 12 V) and velocity 6.2 rad/s (59 rpm
       no-load), AX-12A e-manual (robots.md §2.1). Angle ranges: the xacro's, inside the servo's own
       ±150° (±2.618 rad). Leg chain: hip yaw (twist) -> hip roll (lateral) -> hip pitch (swing) -> knee
       -> ankle pitch (swing) -> ankle roll (lateral), as the Bioloid is built. -->

  <!-- ================================================================== left leg -->
  <!-- Servo ID 8 (hip twist), its body in the torso. xacro: at (0, 0.0385, -0.0655), limits ±0.5. -->
  <joint name="l_hip_yaw" type="revolute">
    <parent link="torso"/>
    <child link="l_hip_yaw_link"/>
    <origin xyz="0 0.0385 -0.0655" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.5" effort="1.5" velocity="6.2"/>
  </joint>
  <link name="l_hip_yaw_link">
    <!-- The twist bracket (FP04-F5) between the twist servo and the hip block: 12 g (estimate). -->
    <inertial>
      <origin xyz="0 0 -0.025" rpy="0 0 0"/>
      <mass value="0.012"/>
      <inertia ixx="2.5e-6" iyy="1.8e-6" izz="2.5e-6" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- Drawn only: the bracket lies between the torso and the hip block. -->
    <visual>
      <origin xyz="0 0 -0.025" rpy="0 0 0"/>
      <geometry><box size="0.03 0.04 0.03"/></geometry>
    </visual>
  </link>
  <!-- Servo ID 10 (hip lateral). xacro: 0.050 below the twist joint; limits ±0.8. -->
  <joint name="l_hip_roll" type="revolute">
    <parent link="l_hip_yaw_link"/>
    <child link="l_hip_roll_link"/>
    <origin xyz="0 0 -0.05" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.8" upper="0.8" effort="1.5" velocity="6.2"/>
  </joint>
  <link name="l_hip_roll_link">
    <!-- The 2-servo hip block: the bodies of IDs 10 and 12 (2 x 54.6 g) + brackets 25 g (estimate).
         Centre of mass and inertia: its collision box. -->
    <inertial>
      <origin xyz="0 0 -0.0135" rpy="0 0 0"/>
      <mass value="0.1342"/>
      <inertia ixx="4.698e-5" iyy="8.706e-5" izz="7.587e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- The xacro's hip-lateral collision box 0.04 x 0.051 x 0.0721 in its rotated link frame, which is
         0.072 x 0.04 x 0.051 in x, y, z here, 0.0135 below the roll axis (the xacro also puts it 0.02
         behind the axis; centred here, as the two servos sit across the axes). -->
    <collision>
      <origin xyz="0 0 -0.0135" rpy="0 0 0"/>
      <geometry><box size="0.072 0.04 0.051"/></geometry>
    </collision>
  </link>
  <!-- Servo ID 12 (hip swing). xacro: at the roll joint; its range [-2, 0.4] / [-0.4, 2] (mirrored
       sides) is 2 rad of flexion and 0.4 of extension: flexion is negative here. -->
  <joint name="l_hip_pitch" type="revolute">
    <parent link="l_hip_roll_link"/>
    <child link="l_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2" upper="0.4" effort="1.5" velocity="6.2"/>
  </joint>
  <link name="l_thigh">
    <!-- The thigh brackets (FP04-F4, FP04-F1): 30 g (estimate); centre of mass mid-thigh. -->
    <inertial>
      <origin xyz="0.00725 0 -0.0375" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="2.007e-5" iyy="1.712e-5" izz="9.065e-6" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- Hip axis to knee axis; 0.035 x 0.049 section like the xacro's thigh boxes. -->
    <collision>
      <origin xyz="0.00725 0 -0.0375" rpy="0 0 0"/>
      <geometry><box size="0.035 0.049 0.075"/></geometry>
    </collision>
  </link>
  <!-- Servo ID 14 (knee). xacro: 0.075 below the hip, 0.0145 offset (forwards: our reading);
       limits [0, 2] (flexion positive). -->
  <joint name="l_knee" type="revolute">
    <parent link="l_thigh"/>
    <child link="l_shank"/>
    <origin xyz="0.0145 0 -0.075" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="2" effort="1.5" velocity="6.2"/>
  </joint>
  <link name="l_shank">
    <!-- The knee servo's body (ID 14, 54.6 g, it turns with the shank as in the xacro) + brackets 20 g
         (estimate); centre of mass mid-shank. -->
    <inertial>
      <origin xyz="-0.00725 0 -0.0355" rpy="0 0 0"/>
      <mass value="0.0746"/>
      <inertia ixx="4.626e-5" iyy="3.895e-5" izz="2.254e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- Knee axis to ankle axis. -->
    <collision>
      <origin xyz="-0.00725 0 -0.0355" rpy="0 0 0"/>
      <geometry><box size="0.035 0.049 0.071"/></geometry>
    </collision>
  </link>
  <!-- Servo ID 16 (ankle swing). xacro: 0.071 below the knee, -0.0145 offset (so the ankle is under the
       hip); its range is 2 rad of dorsiflexion (negative here) and 0.4 of plantar flexion. -->
  <joint name="l_ankle_pitch" type="revolute">
    <parent link="l_shank"/>
    <child link="l_ankle_link"/>
    <origin xyz="-0.0145 0 -0.071" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2" upper="0.4" effort="1.5" velocity="6.2"/>
  </joint>
  <link name="l_ankle_link">
    <!-- The 2-servo ankle block: bodies of IDs 16 and 18 (2 x 54.6 g) + brackets 20 g (estimate). -->
    <inertial>
      <origin xyz="0 0 0.005" rpy="0 0 0"/>
      <mass value="0.1292"/>
      <inertia ixx="5.383e-5" iyy="4.414e-5" izz="4.414e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- Around the ankle axes (the xacro's ankle-swing box is 0.051 x 0.0721 x 0.04). -->
    <collision>
      <origin xyz="0 0 0.005" rpy="0 0 0"/>
      <geometry><box size="0.04 0.05 0.05"/></geometry>
    </collision>
  </link>
  <!-- Servo ID 18 (ankle lateral). xacro: at the ankle pitch joint; limits ±0.8. -->
  <joint name="l_ankle_roll" type="revolute">
    <parent link="l_ankle_link"/>
    <child link="l_foot"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.8" upper="0.8" effort="1.5" velocity="6.2"/>
  </joint>
  <link name="l_foot">
    <!-- Sole plate FP04-F12 + brackets: 45 g (estimate). -->
    <inertial>
      <origin xyz="0 0 -0.0277" rpy="0 0 0"/>
      <mass value="0.045"/>
      <inertia ixx="1.426e-5" iyy="3.856e-5" izz="5.221e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- The xacro's foot collision box 0.101 x 0.061 x 0.009, centred 0.0277 below the ankle:
         its bottom is 0.0322 below the ankle. -->
    <collision>
      <origin xyz="0 0 -0.0277" rpy="0 0 0"/>
      <geometry><box size="0.101 0.061 0.009"/></geometry>
    </collision>
  </link>
  <!-- Force pads: 4 per sole at the corners (like the Interlink FSR pads of dxydas/ros-bioloid,
       robots.md §2.2), 10 x 10 x 4 mm, bottoms 2 mm below the sole box (z = -0.0342), so on flat
       ground only the pads touch; the sole is thus 0.0342 below the ankle. -->
  <rnnc:pad name="l_pad_fl" foot="l" link="l_foot" xyz="0.0455 0.0255 -0.0342" size="0.01 0.01 0.004"/>
  <rnnc:pad name="l_pad_fr" foot="l" link="l_foot" xyz="0.0455 -0.0255 -0.0342" size="0.01 0.01 0.004"/>
  <rnnc:pad name="l_pad_rl" foot="l" link="l_foot" xyz="-0.0455 0.0255 -0.0342" size="0.01 0.01 0.004"/>
  <rnnc:pad name="l_pad_rr" foot="l" link="l_foot" xyz="-0.0455 -0.0255 -0.0342" size="0.01 0.01 0.004"/>

  <!-- ================================================================== right leg -->
  <!-- Servo ID 7 (hip twist), its body in the torso. xacro: at (0, -0.0385, -0.0655), limits ±0.5. -->
  <joint name="r_hip_yaw" type="revolute">
    <parent link="torso"/>
    <child link="r_hip_yaw_link"/>
    <origin xyz="0 -0.0385 -0.0655" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.5" effort="1.5" velocity="6.2"/>
  </joint>
  <link name="r_hip_yaw_link">
    <!-- The twist bracket (FP04-F5) between the twist servo and the hip block: 12 g (estimate). -->
    <inertial>
      <origin xyz="0 0 -0.025" rpy="0 0 0"/>
      <mass value="0.012"/>
      <inertia ixx="2.5e-6" iyy="1.8e-6" izz="2.5e-6" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- Drawn only: the bracket lies between the torso and the hip block. -->
    <visual>
      <origin xyz="0 0 -0.025" rpy="0 0 0"/>
      <geometry><box size="0.03 0.04 0.03"/></geometry>
    </visual>
  </link>
  <!-- Servo ID 9 (hip lateral). xacro: 0.050 below the twist joint; limits ±0.8. -->
  <joint name="r_hip_roll" type="revolute">
    <parent link="r_hip_yaw_link"/>
    <child link="r_hip_roll_link"/>
    <origin xyz="0 0 -0.05" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.8" upper="0.8" effort="1.5" velocity="6.2"/>
  </joint>
  <link name="r_hip_roll_link">
    <!-- The 2-servo hip block: the bodies of IDs 9 and 11 (2 x 54.6 g) + brackets 25 g (estimate).
         Centre of mass and inertia: its collision box. -->
    <inertial>
      <origin xyz="0 0 -0.0135" rpy="0 0 0"/>
      <mass value="0.1342"/>
      <inertia ixx="4.698e-5" iyy="8.706e-5" izz="7.587e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- The xacro's hip-lateral collision box 0.04 x 0.051 x 0.0721 in its rotated link frame, which is
         0.072 x 0.04 x 0.051 in x, y, z here, 0.0135 below the roll axis (the xacro also puts it 0.02
         behind the axis; centred here, as the two servos sit across the axes). -->
    <collision>
      <origin xyz="0 0 -0.0135" rpy="0 0 0"/>
      <geometry><box size="0.072 0.04 0.051"/></geometry>
    </collision>
  </link>
  <!-- Servo ID 11 (hip swing). xacro: at the roll joint; its range [-2, 0.4] / [-0.4, 2] (mirrored
       sides) is 2 rad of flexion and 0.4 of extension: flexion is negative here. -->
  <joint name="r_hip_pitch" type="revolute">
    <parent link="r_hip_roll_link"/>
    <child link="r_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2" upper="0.4" effort="1.5" velocity="6.2"/>
  </joint>
  <link name="r_thigh">
    <!-- The thigh brackets (FP04-F4, FP04-F1): 30 g (estimate); centre of mass mid-thigh. -->
    <inertial>
      <origin xyz="0.00725 0 -0.0375" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="2.007e-5" iyy="1.712e-5" izz="9.065e-6" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- Hip axis to knee axis; 0.035 x 0.049 section like the xacro's thigh boxes. -->
    <collision>
      <origin xyz="0.00725 0 -0.0375" rpy="0 0 0"/>
      <geometry><box size="0.035 0.049 0.075"/></geometry>
    </collision>
  </link>
  <!-- Servo ID 13 (knee). xacro: 0.075 below the hip, 0.0145 offset (forwards: our reading);
       limits [0, 2] (flexion positive). -->
  <joint name="r_knee" type="revolute">
    <parent link="r_thigh"/>
    <child link="r_shank"/>
    <origin xyz="0.0145 0 -0.075" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="2" effort="1.5" velocity="6.2"/>
  </joint>
  <link name="r_shank">
    <!-- The knee servo's body (ID 13, 54.6 g, it turns with the shank as in the xacro) + brackets 20 g
         (estimate); centre of mass mid-shank. -->
    <inertial>
      <origin xyz="-0.00725 0 -0.0355" rpy="0 0 0"/>
      <mass value="0.0746"/>
      <inertia ixx="4.626e-5" iyy="3.895e-5" izz="2.254e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- Knee axis to ankle axis. -->
    <collision>
      <origin xyz="-0.00725 0 -0.0355" rpy="0 0 0"/>
      <geometry><box size="0.035 0.049 0.071"/></geometry>
    </collision>
  </link>
  <!-- Servo ID 15 (ankle swing). xacro: 0.071 below the knee, -0.0145 offset (so the ankle is under the
       hip); its range is 2 rad of dorsiflexion (negative here) and 0.4 of plantar flexion. -->
  <joint name="r_ankle_pitch" type="revolute">
    <parent link="r_shank"/>
    <child link="r_ankle_link"/>
    <origin xyz="-0.0145 0 -0.071" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2" upper="0.4" effort="1.5" velocity="6.2"/>
  </joint>
  <link name="r_ankle_link">
    <!-- The 2-servo ankle block: bodies of IDs 15 and 17 (2 x 54.6 g) + brackets 20 g (estimate). -->
    <inertial>
      <origin xyz="0 0 0.005" rpy="0 0 0"/>
      <mass value="0.1292"/>
      <inertia ixx="5.383e-5" iyy="4.414e-5" izz="4.414e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- Around the ankle axes (the xacro's ankle-swing box is 0.051 x 0.0721 x 0.04). -->
    <collision>
      <origin xyz="0 0 0.005" rpy="0 0 0"/>
      <geometry><box size="0.04 0.05 0.05"/></geometry>
    </collision>
  </link>
  <!-- Servo ID 17 (ankle lateral). xacro: at the ankle pitch joint; limits ±0.8. -->
  <joint name="r_ankle_roll" type="revolute">
    <parent link="r_ankle_link"/>
    <child link="r_foot"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.8" upper="0.8" effort="1.5" velocity="6.2"/>
  </joint>
  <link name="r_foot">
    <!-- Sole plate FP04-F12 + brackets: 45 g (estimate). -->
    <inertial>
      <origin xyz="0 0 -0.0277" rpy="0 0 0"/>
      <mass value="0.045"/>
      <inertia ixx="1.426e-5" iyy="3.856e-5" izz="5.221e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- The xacro's foot collision box 0.101 x 0.061 x 0.009, centred 0.0277 below the ankle:
         its bottom is 0.0322 below the ankle. -->
    <collision>
      <origin xyz="0 0 -0.0277" rpy="0 0 0"/>
      <geometry><box size="0.101 0.061 0.009"/></geometry>
    </collision>
  </link>
  <!-- Force pads: 4 per sole at the corners (like the Interlink FSR pads of dxydas/ros-bioloid,
       robots.md §2.2), 10 x 10 x 4 mm, bottoms 2 mm below the sole box (z = -0.0342), so on flat
       ground only the pads touch; the sole is thus 0.0342 below the ankle. -->
  <rnnc:pad name="r_pad_fl" foot="r" link="r_foot" xyz="0.0455 0.0255 -0.0342" size="0.01 0.01 0.004"/>
  <rnnc:pad name="r_pad_fr" foot="r" link="r_foot" xyz="0.0455 -0.0255 -0.0342" size="0.01 0.01 0.004"/>
  <rnnc:pad name="r_pad_rl" foot="r" link="r_foot" xyz="-0.0455 0.0255 -0.0342" size="0.01 0.01 0.004"/>
  <rnnc:pad name="r_pad_rr" foot="r" link="r_foot" xyz="-0.0455 -0.0255 -0.0342" size="0.01 0.01 0.004"/>

  <!-- Arms hang down at angle 0. Positive shoulder roll raises the left arm sideways (and moves the
       right arm inwards); elbow flexion is negative. -->

  <!-- ================================================================== left arm -->
  <!-- Servo ID 2 (shoulder swing), its body in the torso. xacro: at (0, 0.032, 0); its range [-1, π/2]
       is read as 90° forwards (negative here) and 1 rad backwards (sign UNVERIFIED). -->
  <joint name="l_shoulder_pitch" type="revolute">
    <parent link="torso"/>
    <child link="l_shoulder"/>
    <origin xyz="0 0.032 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5708" upper="1" effort="1.5" velocity="6.2"/>
  </joint>
  <link name="l_shoulder">
    <!-- The shoulder bracket (FP04-F1) from the swing servo's horn to the lateral servo: 10 g (estimate). -->
    <inertial>
      <origin xyz="0 0.022 0" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="3.521e-6" iyy="3.333e-6" izz="2.347e-6" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- The xacro's shoulder collision box 0.052 x 0.039 x 0.036, arm-down axes. -->
    <collision>
      <origin xyz="0 0.022 0" rpy="0 0 0"/>
      <geometry><box size="0.036 0.039 0.052"/></geometry>
    </collision>
  </link>
  <!-- Servo ID 4 (shoulder lateral). xacro: 0.044 outwards from the swing joint (its 0.014 offset along
       the arm at 90° is dropped); limits ±1.5. -->
  <joint name="l_shoulder_roll" type="revolute">
    <parent link="l_shoulder"/>
    <child link="l_upper_arm"/>
    <origin xyz="0 0.044 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.5" upper="1.5" effort="1.5" velocity="6.2"/>
  </joint>
  <link name="l_upper_arm">
    <!-- The lateral servo's body (ID 4, 54.6 g) + brackets 15 g (estimate). -->
    <inertial>
      <origin xyz="0 0 -0.03" rpy="0 0 0"/>
      <mass value="0.0696"/>
      <inertia ixx="5.313e-5" iyy="4.822e-5" izz="1.754e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- The xacro's two upper-arm boxes (0.033 x 0.044/0.052), as one. -->
    <collision>
      <origin xyz="0 0 -0.03" rpy="0 0 0"/>
      <geometry><box size="0.033 0.044 0.085"/></geometry>
    </collision>
  </link>
  <!-- Servo ID 6 (elbow). xacro: 0.0675 from the shoulder-lateral joint; limits ±1.77. -->
  <joint name="l_elbow" type="revolute">
    <parent link="l_upper_arm"/>
    <child link="l_forearm"/>
    <origin xyz="0 0 -0.0675" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.77" upper="1.77" effort="1.5" velocity="6.2"/>
  </joint>
  <link name="l_forearm">
    <!-- The elbow servo's body (ID 6, 54.6 g, it turns with the forearm as in the xacro) + bracket and
         hand 25 g (estimate). -->
    <inertial>
      <origin xyz="0 0 -0.045" rpy="0 0 0"/>
      <mass value="0.0796"/>
      <inertia ixx="7.918e-5" iyy="7.356e-5" izz="2.007e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- Forearm and hand (the xacro's lower-arm, palm and finger boxes reach 0.1 m). -->
    <collision>
      <origin xyz="0 0 -0.045" rpy="0 0 0"/>
      <geometry><box size="0.033 0.044 0.1"/></geometry>
    </collision>
  </link>

  <!-- ================================================================== right arm -->
  <!-- Servo ID 1 (shoulder swing), its body in the torso. xacro: at (0, -0.032, 0); its range [-1, π/2]
       is read as 90° forwards (negative here) and 1 rad backwards (sign UNVERIFIED). -->
  <joint name="r_shoulder_pitch" type="revolute">
    <parent link="torso"/>
    <child link="r_shoulder"/>
    <origin xyz="0 -0.032 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5708" upper="1" effort="1.5" velocity="6.2"/>
  </joint>
  <link name="r_shoulder">
    <!-- The shoulder bracket (FP04-F1) from the swing servo's horn to the lateral servo: 10 g (estimate). -->
    <inertial>
      <origin xyz="0 -0.022 0" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="3.521e-6" iyy="3.333e-6" izz="2.347e-6" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- The xacro's shoulder collision box 0.052 x 0.039 x 0.036, arm-down axes. -->
    <collision>
      <origin xyz="0 -0.022 0" rpy="0 0 0"/>
      <geometry><box size="0.036 0.039 0.052"/></geometry>
    </collision>
  </link>
  <!-- Servo ID 3 (shoulder lateral). xacro: 0.044 outwards from the swing joint (its 0.014 offset along
       the arm at 90° is dropped); limits ±1.5. -->
  <joint name="r_shoulder_roll" type="revolute">
    <parent link="r_shoulder"/>
    <child link="r_upper_arm"/>
    <origin xyz="0 -0.044 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.5" upper="1.5" effort="1.5" velocity="6.2"/>
  </joint>
  <link name="r_upper_arm">
    <!-- The lateral servo's body (ID 3, 54.6 g) + brackets 15 g (estimate). -->
    <inertial>
      <origin xyz="0 0 -0.03" rpy="0 0 0"/>
      <mass value="0.0696"/>
      <inertia ixx="5.313e-5" iyy="4.822e-5" izz="1.754e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- The xacro's two upper-arm boxes (0.033 x 0.044/0.052), as one. -->
    <collision>
      <origin xyz="0 0 -0.03" rpy="0 0 0"/>
      <geometry><box size="0.033 0.044 0.085"/></geometry>
    </collision>
  </link>
  <!-- Servo ID 5 (elbow). xacro: 0.0675 from the shoulder-lateral joint; limits ±1.77. -->
  <joint name="r_elbow" type="revolute">
    <parent link="r_upper_arm"/>
    <child link="r_forearm"/>
    <origin xyz="0 0 -0.0675" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.77" upper="1.77" effort="1.5" velocity="6.2"/>
  </joint>
  <link name="r_forearm">
    <!-- The elbow servo's body (ID 5, 54.6 g, it turns with the forearm as in the xacro) + bracket and
         hand 25 g (estimate). -->
    <inertial>
      <origin xyz="0 0 -0.045" rpy="0 0 0"/>
      <mass value="0.0796"/>
      <inertia ixx="7.918e-5" iyy="7.356e-5" izz="2.007e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- Forearm and hand (the xacro's lower-arm, palm and finger boxes reach 0.1 m). -->
    <collision>
      <origin xyz="0 0 -0.045" rpy="0 0 0"/>
      <geometry><box size="0.033 0.044 0.1"/></geometry>
    </collision>
  </link>

  <!-- ================================================================== servos and posture -->
  <!-- The AX-12 is not a PID servo (robots.md §2.1): within its compliance slope the motor voltage is
       proportional to the position error, clamped at full torque. Modelled as:
       kp 15 N·m/rad: the stall torque 1.5 N·m is reached at an error of 0.1 rad (~6°, 20 counts), a
       stand-in for the compliance slope (how the AX-12's default slope of 32 maps to N·m/rad is not
       documented: UNVERIFIED).
       kd 0.24 N·m·s/rad: small; it is the motor's back-EMF damping seen at the horn, stall torque over
       no-load speed (1.5 / 6.2), which a voltage-driven DC motor always has. For a leg swinging
       about the hip (I ≈ 4.9e-3 kg·m²) critical damping is 2·sqrt(kp·I) ≈ 0.54, so the swing is
       underdamped (ζ ≈ 0.45), as the real servo overshoots a little.
       quantum: goals are whole counts, 300° / 1023 = 0.005118 rad (0.29°).
       deadband: one count, the default compliance margin of 1. -->
  <rnnc:servo joint="*" kp="15" kd="0.24" quantum="0.005118267601156392" deadband="0.005118267601156392"/>

  <!-- Physics: the Bioloid's brackets weigh 10-30 g against a 0.53 kg torso. rapier's iterative
       solver converges slowly on such mass ratios: at the default 4 iterations the standing robot
       chatters and falls within seconds, at 8 it stands (measured with circuits/bioloid/stand.rnn:
       torso pitch RMS 1.0 deg over 20 s). -->
  <rnnc:physics solver_iterations="8"/>

  <!-- A slight crouch, a = 0.25 rad: hip_pitch = -a, knee = 2a, ankle_pitch = -a keeps the soles flat.
       The torso frame is then 0.284 m above the ground (0.296 m with straight legs). The arms are
       0.2 rad out (shoulder roll), the usual Bioloid ready pose: hanging straight down (all angles
       0) the forearms would touch the hip blocks. -->
  <rnnc:initial joint="l_hip_pitch" angle="-0.25"/>
  <rnnc:initial joint="l_knee" angle="0.5"/>
  <rnnc:initial joint="l_ankle_pitch" angle="-0.25"/>
  <rnnc:initial joint="r_hip_pitch" angle="-0.25"/>
  <rnnc:initial joint="r_knee" angle="0.5"/>
  <rnnc:initial joint="r_ankle_pitch" angle="-0.25"/>
  <rnnc:initial joint="l_shoulder_roll" angle="0.2"/>
  <rnnc:initial joint="r_shoulder_roll" angle="-0.2"/>
</robot>
