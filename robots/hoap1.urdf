<?xml version="1.0"?>
<!--
  hoap1: Fujitsu HOAP-1 (2001), 48 cm, 6 kg, 20 joints, for rnnc.

  No public model of HOAP-1 exists (robots.md §1.1), so this one is built from its two successors,
  which share one kinematic family: the HOAP-2 Webots model (cyberbotics/webots,
  projects/robots/fujitsu/hoap2/protos/Hoap2.proto, robots.md §1.2) for the geometry, masses,
  centres of mass, inertias and joint limits, checked against the HOAP-3 manual figures
  (miguelgfierro/hoap3_dynamics, circles/mass_prop_HOAP.m; robots.md §1.3).
  Confirmed for HOAP-1 itself (robots.md §1.1): 48 cm tall, 6 kg, 20 degrees of freedom. The split
  6 per leg + 4 per arm, the chest gyro/accelerometer and the 4 pressure sensors per foot are the
  standard HOAP-1 layout but UNVERIFIED by any checked source.
  How HOAP-2 becomes HOAP-1:
  - Kept from HOAP-2: thigh 0.100 m, shank 0.100 m, hips 0.078 m apart 0.055 m below the waist,
    all three hip axes meeting in one point, the ankle axes meeting in one point, sole 0.040 m below
    the ankle, sole plate 0.094 x 0.062 m, shoulders at y = ±0.0995, 0.09 above the waist, upper arm
    0.101 m.
  - Dropped: HOAP-2's waist joint, its two neck joints and its two wrist joints (HOAP-1 has none);
    the pelvis and head are part of the torso link, the hand part of the forearm.
  - Masses: every HOAP-2 segment mass (which sum to 7.158 kg) times 6.0 / 7.158 = 0.8383, so that
    the total is HOAP-1's 6.0 kg; the limbs are rounded to 0.1 g and the torso takes the remainder,
    so the link masses sum to exactly 6.0000 kg. Inertias: HOAP-2's, times the same factor.
  - Height: HOAP-2 is 0.50 m from sole to head top; HOAP-1's head is lowered so that the top is
    0.48 m above the sole (legs unchanged).
  - Frames: HOAP-2's root frame moved back by 0.034 m so that the torso frame sits above the hip
    joints: torso x = HOAP-2 x + 0.034. HOAP-2's arms point forward at angle 0; here they hang down,
    which shifts the shoulder pitch range by π/2 (see the arm joints).
  Axes (rnnc convention, the same for left and right): yaw about +z, roll about +x, pitch, knee and
  elbow about +y. HOAP-2's legs use the same axes and signs, so its leg limits apply unchanged.
  Frames: z up, x forward, y left; every link frame sits at its joint, all rpy = 0.
-->
<robot name="hoap1" xmlns:rnnc="https://rnnc.dev/urdf">

  <rnnc:provenance>
    Fujitsu HOAP-1: 48 cm, 6 kg, 20 joints (6 per leg, 4 per arm; the split is the standard layout
    but unconfirmed). No public HOAP-1 model exists, so geometry, joint limits and mass
    distribution come from the HOAP-2 Webots model (cyberbotics/webots Hoap2.proto), checked
    against the HOAP-3 manual figures (miguelgfierro/hoap3_dynamics): thigh and shank 0.100 m,
    hips 0.078 m apart, sole 0.040 m below the ankle, sole 0.094 x 0.062 m. HOAP-2 segment
    masses are scaled by 6.0/7.158 to the 6.0 kg total. Servo limits 9 N·m and 5 rad/s are the
    HOAP-2 Webots modelling values, not datasheet figures. Pad layout (4 per sole at the corners)
    and the chest IMU position are estimates.
  </rnnc:provenance>

  <!-- ================================================================== torso (root) -->

  <!-- Root link: HOAP-2's chest (2.376 kg, centre of mass (-0.03, 0, 0.067) in its frame, inertia
       0.008602 0.011272 0.009781) + its pelvis (0.498 kg at (-0.0257, 0, 0.0056), below the dropped waist
       joint) + its head (0.088 kg, moved down to 0.155 above the waist for the 0.48 m height), scaled by
       0.8383 and combined (parallel-axis theorem; the small products of inertia are dropped).
       Mass = 6.0 kg minus the limbs = 2.4826 kg. -->
  <link name="torso">
    <inertial>
      <origin xyz="0.00484985 0 0.0594097" rpy="0 0 0"/>
      <mass value="2.4826"/>
      <inertia ixx="0.009265" iyy="0.01179" izz="0.008515" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- Chest and waist: HOAP-2's main torso box, 0.100 x 0.134 in x and y (its bounding object),
         extended down to z = -0.030 over the pelvis: 0.025 above the hip joints, 10 mm clear of the
         hip blocks. -->
    <collision>
      <origin xyz="0.013 0 0.04675" rpy="0 0 0"/>
      <geometry><box size="0.1 0.134 0.1535"/></geometry>
    </collision>
    <!-- Head: a box standing in for HOAP-2's head sphere (r 0.038), its top 0.185 above the waist
         frame, so that the robot is 0.040 + 0.200 + 0.055 + 0.185 = 0.480 m tall. -->
    <collision>
      <origin xyz="0.0085 0 0.155" rpy="0 0 0"/>
      <geometry><box size="0.06 0.07 0.06"/></geometry>
    </collision>
  </link>

  <!-- Gyro and accelerometer in the chest (robots.md §1.1: "in the chest"; the exact position is
       UNVERIFIED): at the chest's centre line, 0.06 above the waist frame. -->
  <rnnc:imu name="chest" link="torso"><origin xyz="0 0 0.06" rpy="0 0 0"/></rnnc:imu>

  <!-- Leg chain: hip yaw -> hip roll -> hip pitch -> knee -> ankle pitch -> ankle roll. HOAP-2's Webots model
       has hip pitch before hip roll (robots.md §1.2). The three hip axes meet in one point, so both
       orders give the thigh the same orientations (up to joint limits); roll before pitch is the order of the Bioloid and of biped12,
       so that one gait convention (and one inverse kinematics) serves all three robots. Limits are
       HOAP-2's lleg/rleg_joint_1..6 (Hoap2.proto), whose axes and signs equal rnnc's; HOAP-3's
       (robots.md §1.3) are close (knee [0.087, 2.27], ankle pitch ±1.047, ankle roll ±0.436).
       effort 9 N·m and velocity 5 rad/s: every HOAP-2 Webots RotationalMotor's maxTorque and
       maxVelocity, modelling values rather than datasheet ones (no datasheet is public). -->

  <!-- ================================================================== left leg -->
  <!-- HOAP-2: hip yaw anchor at (-0.034, 0.039, -0.055) from the trunk (torso frame: x + 0.034);
       limits of lleg_joint_1 (mirrored for the two sides). -->
  <joint name="l_hip_yaw" type="revolute">
    <parent link="torso"/>
    <child link="l_hip_yaw_link"/>
    <origin xyz="0 0.039 -0.055" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.541052" upper="1.58825" effort="9" velocity="5"/>
  </joint>
  <link name="l_hip_yaw_link">
    <!-- HOAP-2 hip-yaw link: 0.039388 kg x 0.8383; no centre of mass given (taken at the joint);
         inertia: a 0.03 m cube (estimate). -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.033"/>
      <inertia ixx="4.95e-6" iyy="4.95e-6" izz="4.95e-6" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- Drawn only: it sits inside the hip block, so it has no collision shape. -->
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.03 0.03 0.03"/></geometry>
    </visual>
  </link>
  <!-- HOAP-2: the hip roll axis passes through the yaw anchor; limits of lleg_joint_2. -->
  <joint name="l_hip_roll" type="revolute">
    <parent link="l_hip_yaw_link"/>
    <child link="l_hip_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.36652" upper="0.541052" effort="9" velocity="5"/>
  </joint>
  <link name="l_hip_roll_link">
    <!-- HOAP-2's 2-axis hip block (its 'hip-pitch link', 0.438537 kg) x 0.8383, centre of mass at the
         joint (none given); inertia of its box 0.043 x 0.054 x 0.03 (HOAP-2 shape HIP_2). -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.3676"/>
      <inertia ixx="0.0001169" iyy="8.421e-5" izz="0.000146" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.043 0.054 0.03"/></geometry>
    </collision>
  </link>
  <!-- HOAP-2: hip pitch axis through the same point; limits of lleg_joint_3 (flexion is negative). -->
  <joint name="l_hip_pitch" type="revolute">
    <parent link="l_hip_roll_link"/>
    <child link="l_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.43117" upper="1.23918" effort="9" velocity="5"/>
  </joint>
  <link name="l_thigh">
    <!-- HOAP-2 thigh: 0.172696 kg x 0.8383. HOAP-2 gives its centre of mass at the hip,
         (0.0035, 0.0006, -0.0033), and the shank's inertia, which look like copy errors; here the centre
         of mass is mid-thigh, in its bounding box (estimate), with HOAP-2's inertia x 0.8383. -->
    <inertial>
      <origin xyz="0.008 0 -0.05" rpy="0 0 0"/>
      <mass value="0.1448"/>
      <inertia ixx="0.000446" iyy="0.0004434" izz="9.389e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- HOAP-2 UPPER_LEG_BO bounding box. -->
    <collision>
      <origin xyz="0.013 0 -0.045" rpy="0 0 0"/>
      <geometry><box size="0.052 0.063 0.11"/></geometry>
    </collision>
  </link>
  <!-- HOAP-2: knee anchor 0.100 m below the hip (thigh; HOAP-3: 0.105); limits of lleg_joint_4
       (flexion positive). -->
  <joint name="l_knee" type="revolute">
    <parent link="l_thigh"/>
    <child link="l_shank"/>
    <origin xyz="0 0 -0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.017453" upper="2.26893" effort="9" velocity="5"/>
  </joint>
  <link name="l_shank">
    <!-- HOAP-2 shank: 0.285827 kg x 0.8383, centre of mass (0.0117, 0.003, -0.043) (y set to 0 for
         symmetry), inertia 0.000532 0.000529 0.000112 x 0.8383. -->
    <inertial>
      <origin xyz="0.0117 0 -0.043" rpy="0 0 0"/>
      <mass value="0.2396"/>
      <inertia ixx="0.000446" iyy="0.0004434" izz="9.389e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- HOAP-2 LOWER_LEG_BO bounding box. -->
    <collision>
      <origin xyz="0.008 0 -0.05" rpy="0 0 0"/>
      <geometry><box size="0.055 0.063 0.1"/></geometry>
    </collision>
  </link>
  <!-- HOAP-2: ankle anchor 0.100 m below the knee (shank; HOAP-3: 0.105); limits of lleg_joint_5. -->
  <joint name="l_ankle_pitch" type="revolute">
    <parent link="l_shank"/>
    <child link="l_ankle_link"/>
    <origin xyz="0 0 -0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.06465" upper="1.06465" effort="9" velocity="5"/>
  </joint>
  <link name="l_ankle_link">
    <!-- HOAP-2 ankle-pitch link: 0.171128 kg x 0.8383, centre of mass (0.0047, 0.0008, 0.0032) (y = 0).
         HOAP-2's inertia (2e-6 ...) is too small for 0.17 kg; a 0.04 x 0.05 x 0.03 box is used (estimate). -->
    <inertial>
      <origin xyz="0.0047 0 0.0032" rpy="0 0 0"/>
      <mass value="0.1435"/>
      <inertia ixx="4.066e-5" iyy="2.99e-5" izz="4.903e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- The ankle's 2-axis block (estimate; HOAP-2 gives it no bounding object). -->
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.04 0.05 0.03"/></geometry>
    </collision>
  </link>
  <!-- HOAP-2: the ankle roll axis passes through the ankle pitch anchor; limits of lleg_joint_6. -->
  <joint name="l_ankle_roll" type="revolute">
    <parent link="l_ankle_link"/>
    <child link="l_foot"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.43633" upper="0.43633" effort="9" velocity="5"/>
  </joint>
  <link name="l_foot">
    <!-- HOAP-2 foot (0.136753 kg at (0.0038, 0, -0.0249)) + its touch-sensor plate (0.02 kg at
         (0.0112, 0, -0.033)), x 0.8383, combined; the product of inertia ixz (-8e-6) is dropped. -->
    <inertial>
      <origin xyz="0.00476595 0 -0.0259101" rpy="0 0 0"/>
      <mass value="0.1314"/>
      <inertia ixx="7.287e-5" iyy="0.0001309" izz="0.0001493" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- The sole: HOAP-2's touch plate is 0.094 x 0.062 m centred 0.0112 ahead of the ankle, its bottom
         0.0405 below the ankle (HOAP-3: 0.040). The box's bottom is at -0.038 so that the pads below it
         make the sole 0.040 below the ankle. -->
    <collision>
      <origin xyz="0.0112 0 -0.0255" rpy="0 0 0"/>
      <geometry><box size="0.094 0.062 0.025"/></geometry>
    </collision>
  </link>
  <!-- Force pads: 4 per sole at the corners (robots.md §1.1, "4 pressure sensors per foot (at the
       corners)", UNVERIFIED; HOAP-2's Webots model has one plate per sole instead). 10 x 10 x 4 mm,
       inside the sole's outline, bottoms 2 mm below the sole box (z = -0.040), so on flat ground only
       the pads touch. -->
  <rnnc:pad name="l_pad_fl" foot="l" link="l_foot" xyz="0.0532 0.026 -0.04" size="0.01 0.01 0.004"/>
  <rnnc:pad name="l_pad_fr" foot="l" link="l_foot" xyz="0.0532 -0.026 -0.04" size="0.01 0.01 0.004"/>
  <rnnc:pad name="l_pad_rl" foot="l" link="l_foot" xyz="-0.0308 0.026 -0.04" size="0.01 0.01 0.004"/>
  <rnnc:pad name="l_pad_rr" foot="l" link="l_foot" xyz="-0.0308 -0.026 -0.04" size="0.01 0.01 0.004"/>

  <!-- ================================================================== right leg -->
  <!-- HOAP-2: hip yaw anchor at (-0.034, -0.039, -0.055) from the trunk (torso frame: x + 0.034);
       limits of rleg_joint_1 (mirrored for the two sides). -->
  <joint name="r_hip_yaw" type="revolute">
    <parent link="torso"/>
    <child link="r_hip_yaw_link"/>
    <origin xyz="0 -0.039 -0.055" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.58825" upper="0.541052" effort="9" velocity="5"/>
  </joint>
  <link name="r_hip_yaw_link">
    <!-- HOAP-2 hip-yaw link: 0.039388 kg x 0.8383; no centre of mass given (taken at the joint);
         inertia: a 0.03 m cube (estimate). -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.033"/>
      <inertia ixx="4.95e-6" iyy="4.95e-6" izz="4.95e-6" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- Drawn only: it sits inside the hip block, so it has no collision shape. -->
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.03 0.03 0.03"/></geometry>
    </visual>
  </link>
  <!-- HOAP-2: the hip roll axis passes through the yaw anchor; limits of rleg_joint_2. -->
  <joint name="r_hip_roll" type="revolute">
    <parent link="r_hip_yaw_link"/>
    <child link="r_hip_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.541052" upper="0.36652" effort="9" velocity="5"/>
  </joint>
  <link name="r_hip_roll_link">
    <!-- HOAP-2's 2-axis hip block (its 'hip-pitch link', 0.438537 kg) x 0.8383, centre of mass at the
         joint (none given); inertia of its box 0.043 x 0.054 x 0.03 (HOAP-2 shape HIP_2). -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.3676"/>
      <inertia ixx="0.0001169" iyy="8.421e-5" izz="0.000146" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.043 0.054 0.03"/></geometry>
    </collision>
  </link>
  <!-- HOAP-2: hip pitch axis through the same point; limits of rleg_joint_3 (flexion is negative). -->
  <joint name="r_hip_pitch" type="revolute">
    <parent link="r_hip_roll_link"/>
    <child link="r_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.43117" upper="1.23918" effort="9" velocity="5"/>
  </joint>
  <link name="r_thigh">
    <!-- HOAP-2 thigh: 0.172696 kg x 0.8383. HOAP-2 gives its centre of mass at the hip,
         (0.0035, 0.0006, -0.0033), and the shank's inertia, which look like copy errors; here the centre
         of mass is mid-thigh, in its bounding box (estimate), with HOAP-2's inertia x 0.8383. -->
    <inertial>
      <origin xyz="0.008 0 -0.05" rpy="0 0 0"/>
      <mass value="0.1448"/>
      <inertia ixx="0.000446" iyy="0.0004434" izz="9.389e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- HOAP-2 UPPER_LEG_BO bounding box. -->
    <collision>
      <origin xyz="0.013 0 -0.045" rpy="0 0 0"/>
      <geometry><box size="0.052 0.063 0.11"/></geometry>
    </collision>
  </link>
  <!-- HOAP-2: knee anchor 0.100 m below the hip (thigh; HOAP-3: 0.105); limits of rleg_joint_4
       (flexion positive). -->
  <joint name="r_knee" type="revolute">
    <parent link="r_thigh"/>
    <child link="r_shank"/>
    <origin xyz="0 0 -0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.017453" upper="2.26893" effort="9" velocity="5"/>
  </joint>
  <link name="r_shank">
    <!-- HOAP-2 shank: 0.285827 kg x 0.8383, centre of mass (0.0117, 0.003, -0.043) (y set to 0 for
         symmetry), inertia 0.000532 0.000529 0.000112 x 0.8383. -->
    <inertial>
      <origin xyz="0.0117 0 -0.043" rpy="0 0 0"/>
      <mass value="0.2396"/>
      <inertia ixx="0.000446" iyy="0.0004434" izz="9.389e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- HOAP-2 LOWER_LEG_BO bounding box. -->
    <collision>
      <origin xyz="0.008 0 -0.05" rpy="0 0 0"/>
      <geometry><box size="0.055 0.063 0.1"/></geometry>
    </collision>
  </link>
  <!-- HOAP-2: ankle anchor 0.100 m below the knee (shank; HOAP-3: 0.105); limits of rleg_joint_5. -->
  <joint name="r_ankle_pitch" type="revolute">
    <parent link="r_shank"/>
    <child link="r_ankle_link"/>
    <origin xyz="0 0 -0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.06465" upper="1.06465" effort="9" velocity="5"/>
  </joint>
  <link name="r_ankle_link">
    <!-- HOAP-2 ankle-pitch link: 0.171128 kg x 0.8383, centre of mass (0.0047, 0.0008, 0.0032) (y = 0).
         HOAP-2's inertia (2e-6 ...) is too small for 0.17 kg; a 0.04 x 0.05 x 0.03 box is used (estimate). -->
    <inertial>
      <origin xyz="0.0047 0 0.0032" rpy="0 0 0"/>
      <mass value="0.1435"/>
      <inertia ixx="4.066e-5" iyy="2.99e-5" izz="4.903e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- The ankle's 2-axis block (estimate; HOAP-2 gives it no bounding object). -->
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.04 0.05 0.03"/></geometry>
    </collision>
  </link>
  <!-- HOAP-2: the ankle roll axis passes through the ankle pitch anchor; limits of rleg_joint_6. -->
  <joint name="r_ankle_roll" type="revolute">
    <parent link="r_ankle_link"/>
    <child link="r_foot"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.43633" upper="0.43633" effort="9" velocity="5"/>
  </joint>
  <link name="r_foot">
    <!-- HOAP-2 foot (0.136753 kg at (0.0038, 0, -0.0249)) + its touch-sensor plate (0.02 kg at
         (0.0112, 0, -0.033)), x 0.8383, combined; the product of inertia ixz (-8e-6) is dropped. -->
    <inertial>
      <origin xyz="0.00476595 0 -0.0259101" rpy="0 0 0"/>
      <mass value="0.1314"/>
      <inertia ixx="7.287e-5" iyy="0.0001309" izz="0.0001493" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- The sole: HOAP-2's touch plate is 0.094 x 0.062 m centred 0.0112 ahead of the ankle, its bottom
         0.0405 below the ankle (HOAP-3: 0.040). The box's bottom is at -0.038 so that the pads below it
         make the sole 0.040 below the ankle. -->
    <collision>
      <origin xyz="0.0112 0 -0.0255" rpy="0 0 0"/>
      <geometry><box size="0.094 0.062 0.025"/></geometry>
    </collision>
  </link>
  <!-- Force pads: 4 per sole at the corners (robots.md §1.1, "4 pressure sensors per foot (at the
       corners)", UNVERIFIED; HOAP-2's Webots model has one plate per sole instead). 10 x 10 x 4 mm,
       inside the sole's outline, bottoms 2 mm below the sole box (z = -0.040), so on flat ground only
       the pads touch. -->
  <rnnc:pad name="r_pad_fl" foot="r" link="r_foot" xyz="0.0532 0.026 -0.04" size="0.01 0.01 0.004"/>
  <rnnc:pad name="r_pad_fr" foot="r" link="r_foot" xyz="0.0532 -0.026 -0.04" size="0.01 0.01 0.004"/>
  <rnnc:pad name="r_pad_rl" foot="r" link="r_foot" xyz="-0.0308 0.026 -0.04" size="0.01 0.01 0.004"/>
  <rnnc:pad name="r_pad_rr" foot="r" link="r_foot" xyz="-0.0308 -0.026 -0.04" size="0.01 0.01 0.004"/>

  <!-- Arms hang down at angle 0. HOAP-2's arms point forward at 0 (its upper arm lies along +x), so:
       shoulder pitch = HOAP-2's - π/2 (same axis +y), shoulder roll = HOAP-2's (its axis z becomes +x),
       arm yaw = -HOAP-2's (its axis x becomes -z; the range is symmetric), elbow = HOAP-2's (+y).
       Positive shoulder roll raises the left arm sideways (and moves the right arm inwards). -->

  <!-- ================================================================== left arm -->
  <!-- HOAP-2: shoulder anchor (-0.034, 0.0995, 0.09); limits of larm_joint_1, [-1.5882, 2.6354], minus π/2
       (negative raises the arm forwards). -->
  <joint name="l_shoulder_pitch" type="revolute">
    <parent link="torso"/>
    <child link="l_shoulder"/>
    <origin xyz="0 0.0995 0.09" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.159" upper="1.0646" effort="9" velocity="5"/>
  </joint>
  <link name="l_shoulder">
    <!-- HOAP-2 shoulder-pitch link: 0.199031 kg x 0.8383, centre of mass at the joint (none given);
         inertia of a 0.03 m cube (estimate). -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1668"/>
      <inertia ixx="2.502e-5" iyy="2.502e-5" izz="2.502e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- The shoulder pitch motor housing (estimate). -->
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.03 0.03 0.03"/></geometry>
    </collision>
  </link>
  <!-- HOAP-2: through the shoulder anchor; limits of larm_joint_2 as in Hoap2.proto (robots.md's table
       lists the left range as [-1.68, 0.017], which is the right arm's). -->
  <joint name="l_shoulder_roll" type="revolute">
    <parent link="l_shoulder"/>
    <child link="l_shoulder_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.0175" upper="1.6755" effort="9" velocity="5"/>
  </joint>
  <link name="l_shoulder_roll_link">
    <!-- HOAP-2 shoulder-roll link: 0.201439 kg x 0.8383, centre of mass (0.0099, 0, -0.0023) and inertia
         0.000258 0.000278 0.000086 turned from arm-forward to arm-down axes. -->
    <inertial>
      <origin xyz="-0.0023 0 -0.0099" rpy="0 0 0"/>
      <mass value="0.1689"/>
      <inertia ixx="7.209e-5" iyy="0.000233" izz="0.0002163" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- HOAP-2 SHOULDER_BO, turned to arm-down axes. -->
    <collision>
      <origin xyz="-0.021 0 -0.0045" rpy="0 0 0"/>
      <geometry><box size="0.096 0.044 0.053"/></geometry>
    </collision>
  </link>
  <!-- HOAP-2: through the shoulder anchor; limits of larm_joint_3. -->
  <joint name="l_arm_yaw" type="revolute">
    <parent link="l_shoulder_roll_link"/>
    <child link="l_upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5882" upper="1.5882" effort="9" velocity="5"/>
  </joint>
  <link name="l_upper_arm">
    <!-- HOAP-2 upper arm: 0.218287 kg x 0.8383, centre of mass 0.068 along the arm, inertia
         0.000056 0.000105 0.000117 turned to arm-down axes. -->
    <inertial>
      <origin xyz="0 0 -0.068" rpy="0 0 0"/>
      <mass value="0.183"/>
      <inertia ixx="9.808e-5" iyy="8.802e-5" izz="4.694e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- HOAP-2 UPPER_ARM_BO, turned to arm-down axes. -->
    <collision>
      <origin xyz="0 0 -0.066" rpy="0 0 0"/>
      <geometry><box size="0.035 0.042 0.067"/></geometry>
    </collision>
  </link>
  <!-- HOAP-2: elbow 0.101 m from the shoulder; limits of larm_joint_4 (flexion is negative). -->
  <joint name="l_elbow" type="revolute">
    <parent link="l_upper_arm"/>
    <child link="l_forearm"/>
    <origin xyz="0 0 -0.101" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0071" upper="0.01745" effort="9" velocity="5"/>
  </joint>
  <link name="l_forearm">
    <!-- HOAP-2 forearm (0.167592 kg, centre of mass 0.046 along) + its hand (0.0472 kg at the wrist,
         0.100 from the elbow; HOAP-1 has no wrist joint), x 0.8383, combined. -->
    <inertial>
      <origin xyz="-0.00413534 0 -0.0580614" rpy="0 0 0"/>
      <mass value="0.1801"/>
      <inertia ixx="0.0002158" iyy="0.0002007" izz="4.194e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- HOAP-2 lower-arm bounding boxes, as one box (turned to arm-down axes). -->
    <collision>
      <origin xyz="0 0 -0.04" rpy="0 0 0"/>
      <geometry><box size="0.03 0.042 0.08"/></geometry>
    </collision>
    <!-- The hand (HOAP-2 FINGER_BO, simplified). -->
    <collision>
      <origin xyz="0 0 -0.105" rpy="0 0 0"/>
      <geometry><box size="0.02 0.02 0.05"/></geometry>
    </collision>
  </link>

  <!-- ================================================================== right arm -->
  <!-- HOAP-2: shoulder anchor (-0.034, -0.0995, 0.09); limits of rarm_joint_1, [-1.5882, 2.6354], minus π/2
       (negative raises the arm forwards). -->
  <joint name="r_shoulder_pitch" type="revolute">
    <parent link="torso"/>
    <child link="r_shoulder"/>
    <origin xyz="0 -0.0995 0.09" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.159" upper="1.0646" effort="9" velocity="5"/>
  </joint>
  <link name="r_shoulder">
    <!-- HOAP-2 shoulder-pitch link: 0.199031 kg x 0.8383, centre of mass at the joint (none given);
         inertia of a 0.03 m cube (estimate). -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1668"/>
      <inertia ixx="2.502e-5" iyy="2.502e-5" izz="2.502e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- The shoulder pitch motor housing (estimate). -->
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.03 0.03 0.03"/></geometry>
    </collision>
  </link>
  <!-- HOAP-2: through the shoulder anchor; limits of rarm_joint_2 as in Hoap2.proto (robots.md's table
       lists the left range as [-1.68, 0.017], which is the right arm's). -->
  <joint name="r_shoulder_roll" type="revolute">
    <parent link="r_shoulder"/>
    <child link="r_shoulder_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.6755" upper="0.0175" effort="9" velocity="5"/>
  </joint>
  <link name="r_shoulder_roll_link">
    <!-- HOAP-2 shoulder-roll link: 0.201439 kg x 0.8383, centre of mass (0.0099, 0, -0.0023) and inertia
         0.000258 0.000278 0.000086 turned from arm-forward to arm-down axes. -->
    <inertial>
      <origin xyz="-0.0023 0 -0.0099" rpy="0 0 0"/>
      <mass value="0.1689"/>
      <inertia ixx="7.209e-5" iyy="0.000233" izz="0.0002163" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- HOAP-2 SHOULDER_BO, turned to arm-down axes. -->
    <collision>
      <origin xyz="-0.021 0 -0.0045" rpy="0 0 0"/>
      <geometry><box size="0.096 0.044 0.053"/></geometry>
    </collision>
  </link>
  <!-- HOAP-2: through the shoulder anchor; limits of rarm_joint_3. -->
  <joint name="r_arm_yaw" type="revolute">
    <parent link="r_shoulder_roll_link"/>
    <child link="r_upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5882" upper="1.5882" effort="9" velocity="5"/>
  </joint>
  <link name="r_upper_arm">
    <!-- HOAP-2 upper arm: 0.218287 kg x 0.8383, centre of mass 0.068 along the arm, inertia
         0.000056 0.000105 0.000117 turned to arm-down axes. -->
    <inertial>
      <origin xyz="0 0 -0.068" rpy="0 0 0"/>
      <mass value="0.183"/>
      <inertia ixx="9.808e-5" iyy="8.802e-5" izz="4.694e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- HOAP-2 UPPER_ARM_BO, turned to arm-down axes. -->
    <collision>
      <origin xyz="0 0 -0.066" rpy="0 0 0"/>
      <geometry><box size="0.035 0.042 0.067"/></geometry>
    </collision>
  </link>
  <!-- HOAP-2: elbow 0.101 m from the shoulder; limits of rarm_joint_4 (flexion is negative). -->
  <joint name="r_elbow" type="revolute">
    <parent link="r_upper_arm"/>
    <child link="r_forearm"/>
    <origin xyz="0 0 -0.101" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0071" upper="0.01745" effort="9" velocity="5"/>
  </joint>
  <link name="r_forearm">
    <!-- HOAP-2 forearm (0.167592 kg, centre of mass 0.046 along) + its hand (0.0472 kg at the wrist,
         0.100 from the elbow; HOAP-1 has no wrist joint), x 0.8383, combined. -->
    <inertial>
      <origin xyz="-0.00413534 0 -0.0580614" rpy="0 0 0"/>
      <mass value="0.1801"/>
      <inertia ixx="0.0002158" iyy="0.0002007" izz="4.194e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- HOAP-2 lower-arm bounding boxes, as one box (turned to arm-down axes). -->
    <collision>
      <origin xyz="0 0 -0.04" rpy="0 0 0"/>
      <geometry><box size="0.03 0.042 0.08"/></geometry>
    </collision>
    <!-- The hand (HOAP-2 FINGER_BO, simplified). -->
    <collision>
      <origin xyz="0 0 -0.105" rpy="0 0 0"/>
      <geometry><box size="0.02 0.02 0.05"/></geometry>
    </collision>
  </link>

  <!-- ================================================================== servos and posture -->
  <!-- kp 60 N·m/rad and kd 0.6 N·m·s/rad for every joint: the torque limit of 9 N·m is reached at an
       error of 0.15 rad, kd/kp = 10 ms, and a leg swinging about the hip (I ≈ 0.018 kg·m²) is damped
       at ζ ≈ 0.3. rnnc's choice (HOAP's servo gains are not public).
       HOAP's DC servos are taken to follow continuous goals: quantum and deadband 0 (assumption).
       armature 0.001 kg·m²: a geared DC servo's rotor, felt at the joint as N²·J_rotor (e.g. 1e-7 kg·m²
       through 100:1). HOAP's gearing is not public; MuJoCo Menagerie's Robotis OP3 uses 0.045 for its
       MX-28s, so 0.001 is a low estimate. Without it the solver lets a stance hip give way by 0.18 rad
       and the swing foot never leaves the ground (docs/robots.md §9). -->
  <rnnc:servo joint="*" kp="60" kd="0.6" quantum="0" deadband="0" armature="0.001"/>

  <!-- A slight crouch, a = 0.25 rad: hip_pitch = -a, knee = 2a, ankle_pitch = -a keeps the soles flat.
       The torso frame is then 0.289 m above the ground (0.295 m with straight legs); arms hang. -->
  <rnnc:initial joint="l_hip_pitch" angle="-0.25"/>
  <rnnc:initial joint="l_knee" angle="0.5"/>
  <rnnc:initial joint="l_ankle_pitch" angle="-0.25"/>
  <rnnc:initial joint="r_hip_pitch" angle="-0.25"/>
  <rnnc:initial joint="r_knee" angle="0.5"/>
  <rnnc:initial joint="r_ankle_pitch" angle="-0.25"/>
</robot>
