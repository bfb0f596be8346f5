<?xml version="1.0"?>
<!--
  biped12: the 12-joint box biped of seed 001, for rnnc.

  Source: Einsbon/bipedal-robot-walking-simulation, humanoid_leg_12dof.8.urdf (by Sunbin Kim), as
  summarised in rnnc's robot reference notes (robots.md §3.1). Every length and mass below is that
  file's, except where a comment says otherwise. What changed, and why:
  - Joint and link names follow rnnc's motor ports (jointHipLZ → l_hip_yaw, jointHipLX → l_hip_roll,
    jointHipLY → l_hip_pitch, jointKneeLY → l_knee, jointankleLY → l_ankle_pitch,
    jointankleLX → l_ankle_roll; R → r_). The axes are the source's (z, x, y, y, y, x, all positive),
    which are already rnnc's convention: knee flexion is a positive angle.
  - The source's six joint carriers per leg (hipCylinderLZ ... ankleCylinderLX) have mass 0 and zero
    inertia, with all mass on fixed-jointed "decoration" links. Here each carrier is merged with
    the boxes welded to it (robots.md §3.1: "a rapier port must merge each fixed child into its
    revolute child body"), so every link has mass. Merged inertias: the parallel-axis theorem.
  - The source's <inertial> elements have no <origin>, so PyBullet puts every box's mass at its link
    frame (the joint). Here each mass sits at the centre of its box, where the geometry says it is.
  - The torso box ("body", 0.8 kg, 0.092 above the waist) stays a separate link welded by a fixed
    joint; rnnc's reader merges it into the root link `waist`.
  - Feet: four rnnc force pads per sole (the source has none), 2 mm below the sole box, so the sole
    is 0.032 m below the ankle rather than the source's 0.030.
  - Collision boxes: the thigh and shank plates stop 5 mm short of the hip and ankle axes, so that
    links no joint connects do not touch when the legs bend (PyBullet ignores such self-contacts).
  - Servos: effort 2 N·m and velocity 10 rad/s instead of the source's placeholder 10 N·m (see the
    <rnnc:servo> comment). Joint limits: the source's ±3 rad, kept as given (placeholders too).
  Frames: z up, x forward, y left; every link frame sits at its joint, all rpy = 0.
-->
<robot name="biped12" xmlns:rnnc="https://rnnc.dev/urdf">

  <rnnc:provenance>
    The 12-joint box biped of seed 001: Einsbon/bipedal-robot-walking-simulation,
    humanoid_leg_12dof.8.urdf (Sunbin Kim). Lengths and masses are that file's: thigh and shank
    0.110 m, hip joints at y = ±0.03525 (70.5 mm apart) 0.053 m below the waist, total mass
    1.744 kg. Its massless joint carriers are merged with the motor boxes welded to them, and
    each box's mass sits at the box centre. Servo torque 2 N·m and speed 10 rad/s follow the
    seed's motor controller (1.5–2 N·m, 5–10 rad/s), not the URDF's placeholder 10 N·m; kp and
    kd are rnnc's choice. Force pads are an rnnc addition.
  </rnnc:provenance>

  <!-- ================================================================== waist (root) and torso -->

  <!-- Root link: the source's "waist" box 0.0285 x 0.093 x 0.034 m, 0.116 kg (source figures;
       the inertia is the box formula m(b²+c²)/12 ..., equal to the source's). The torso box is welded
       to it below, so the root body is waist + torso = 0.916 kg. -->
  <link name="waist">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.116"/>
      <inertia ixx="9.478e-5" iyy="1.903e-5" izz="9.146e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.0285 0.093 0.034"/></geometry>
    </collision>
  </link>

  <!-- Source: joint "fixed_waist", body 0.092 m above the waist. rnnc merges the two links. -->
  <joint name="waist_body" type="fixed">
    <parent link="waist"/>
    <child link="body"/>
    <origin xyz="0 0 0.092" rpy="0 0 0"/>
  </joint>

  <!-- The source's torso ("body"): box 0.05 x 0.11 x 0.15 m, 0.8 kg (source figures; box inertia). -->
  <link name="body">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.002307" iyy="0.001667" izz="0.0009733" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.05 0.11 0.15"/></geometry>
    </collision>
  </link>

  <!-- The IMU sits at the torso box's centre (the source has no IMU: an rnnc addition). -->
  <rnnc:imu name="torso" link="body"><origin xyz="0 0 0" rpy="0 0 0"/></rnnc:imu>

  <!-- ================================================================== left leg -->
  <!-- Source: jointHipLZ at (0, 0.03525, -0.053) in the waist (hips 70.5 mm apart); limits ±3 rad as given. -->
  <joint name="l_hip_yaw" type="revolute">
    <parent link="waist"/>
    <child link="l_hip_yaw_link"/>
    <origin xyz="0 0.03525 -0.053" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="2" velocity="10"/>
  </joint>
  <link name="l_hip_yaw_link">
    <!-- hipCylinderLZ (massless) + hipBridgeL: 0.03 kg box 0.0685 x 0.02 x 0.046 at (-0.017, 0, 0.023) (source). -->
    <inertial>
      <origin xyz="-0.017 0 0.023" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="6.29e-6" iyy="1.702e-5" izz="1.273e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision>
      <origin xyz="-0.017 0 0.023" rpy="0 0 0"/>
      <geometry><box size="0.0685 0.02 0.046"/></geometry>
    </collision>
  </link>
  <!-- Source: jointHipLX, at the yaw joint (roll, pitch and yaw axes meet in one point). -->
  <joint name="l_hip_roll" type="revolute">
    <parent link="l_hip_yaw_link"/>
    <child link="l_hip_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" effort="2" velocity="10"/>
  </joint>
  <link name="l_hip_roll_link">
    <!-- hipCylinderLX (massless) + hipMotorLF + hipMotorLB: two 0.058 kg motor boxes (source),
         merged: 0.116 kg, centre of mass between the boxes, parallel-axis inertia. -->
    <inertial>
      <origin xyz="-0.01575 0 -0.01225" rpy="0 0 0"/>
      <mass value="0.116"/>
      <inertia ixx="3.041e-5" iyy="5.919e-5" izz="4.78e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.01225" rpy="0 0 0"/>
      <geometry><box size="0.0285 0.034 0.0465"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.0315 0 -0.01225" rpy="0 0 0"/>
      <geometry><box size="0.034 0.0285 0.0465"/></geometry>
    </collision>
  </link>
  <!-- Source: jointHipLY, at the roll joint. -->
  <joint name="l_hip_pitch" type="revolute">
    <parent link="l_hip_roll_link"/>
    <child link="l_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="2" velocity="10"/>
  </joint>
  <link name="l_thigh">
    <!-- hipCylinderLY (massless) + legUpL: 0.03 kg plate 0.02 x 0.04 x 0.11 (source). -->
    <inertial>
      <origin xyz="0 0 -0.055" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="3.425e-5" iyy="3.125e-5" izz="5e-6" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- The plate, its top 5 mm below the hip axis (the source's starts at the axis, so its corners
         would dip into the hip bridge when the hip bends; PyBullet does not collide a robot with itself). -->
    <collision>
      <origin xyz="0 0 -0.0575" rpy="0 0 0"/>
      <geometry><box size="0.02 0.04 0.105"/></geometry>
    </collision>
  </link>
  <!-- Source: jointKneeLY, 0.110 m below the hip (thigh length). -->
  <joint name="l_knee" type="revolute">
    <parent link="l_thigh"/>
    <child link="l_shank"/>
    <origin xyz="0 0 -0.11" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="2" velocity="10"/>
  </joint>
  <link name="l_shank">
    <!-- kneeCylinderLY (massless) + kneeMotorL (0.058 kg) + legDownL (0.03 kg plate) (source), merged: 0.088 kg. -->
    <inertial>
      <origin xyz="0 0 -0.0331733" rpy="0 0 0"/>
      <mass value="0.088"/>
      <inertia ixx="0.0001068" iyy="0.0001055" izz="1.451e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.01225" rpy="0 0 0"/>
      <geometry><box size="0.034 0.0285 0.0465"/></geometry>
    </collision>
    <!-- The plate, its bottom 5 mm above the ankle axis (the source's reaches the axis; see the thigh). -->
    <collision>
      <origin xyz="0 0 -0.071125" rpy="0 0 0"/>
      <geometry><box size="0.02 0.04 0.06975"/></geometry>
    </collision>
  </link>
  <!-- Source: jointankleLY, 0.110 m below the knee (shank length). -->
  <joint name="l_ankle_pitch" type="revolute">
    <parent link="l_shank"/>
    <child link="l_ankle_link"/>
    <origin xyz="0 0 -0.11" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="2" velocity="10"/>
  </joint>
  <link name="l_ankle_link">
    <!-- ankleCylinderLY (massless) + ankleMotorLF + ankleMotorLB: two 0.058 kg boxes (source), merged: 0.116 kg. -->
    <inertial>
      <origin xyz="-0.01575 0 0.01225" rpy="0 0 0"/>
      <mass value="0.116"/>
      <inertia ixx="3.041e-5" iyy="5.919e-5" izz="4.78e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.01225" rpy="0 0 0"/>
      <geometry><box size="0.0285 0.034 0.0465"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.0315 0 0.01225" rpy="0 0 0"/>
      <geometry><box size="0.034 0.0285 0.0465"/></geometry>
    </collision>
  </link>
  <!-- Source: jointankleLX, at the ankle pitch joint. -->
  <joint name="l_ankle_roll" type="revolute">
    <parent link="l_ankle_link"/>
    <child link="l_foot"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" effort="2" velocity="10"/>
  </joint>
  <link name="l_foot">
    <!-- ankleCylinderLX (massless) + footBridgeL (0.009 kg) + footL (0.025 kg) (source), merged: 0.034 kg. -->
    <inertial>
      <origin xyz="-0.0045 0 -0.0180147" rpy="0 0 0"/>
      <mass value="0.034"/>
      <inertia ixx="7.183e-6" iyy="2.794e-5" izz="3.177e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- footBridgeL (source). -->
    <collision>
      <origin xyz="-0.017 0 -0.0125" rpy="0 0 0"/>
      <geometry><box size="0.0685 0.02 0.025"/></geometry>
    </collision>
    <!-- The sole: the source's foot collision box 0.10 x 0.05 x 0.02, centre 0.02 below the ankle,
         so its bottom is 0.030 below the ankle. -->
    <collision>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><box size="0.1 0.05 0.02"/></geometry>
    </collision>
  </link>
  <!-- Force pads (rnnc addition): 10 x 10 x 4 mm at the sole box's corners, their bottoms 2 mm below
       the box's bottom (z = -0.032), so that on flat ground only the pads touch. -->
  <rnnc:pad name="l_pad_fl" foot="l" link="l_foot" xyz="0.045 0.02 -0.032" size="0.01 0.01 0.004"/>
  <rnnc:pad name="l_pad_fr" foot="l" link="l_foot" xyz="0.045 -0.02 -0.032" size="0.01 0.01 0.004"/>
  <rnnc:pad name="l_pad_rl" foot="l" link="l_foot" xyz="-0.045 0.02 -0.032" size="0.01 0.01 0.004"/>
  <rnnc:pad name="l_pad_rr" foot="l" link="l_foot" xyz="-0.045 -0.02 -0.032" size="0.01 0.01 0.004"/>

  <!-- ================================================================== right leg -->
  <!-- Source: jointHipRZ at (0, -0.03525, -0.053) in the waist (hips 70.5 mm apart); limits ±3 rad as given. -->
  <joint name="r_hip_yaw" type="revolute">
    <parent link="waist"/>
    <child link="r_hip_yaw_link"/>
    <origin xyz="0 -0.03525 -0.053" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="2" velocity="10"/>
  </joint>
  <link name="r_hip_yaw_link">
    <!-- hipCylinderRZ (massless) + hipBridgeR: 0.03 kg box 0.0685 x 0.02 x 0.046 at (-0.017, 0, 0.023) (source). -->
    <inertial>
      <origin xyz="-0.017 0 0.023" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="6.29e-6" iyy="1.702e-5" izz="1.273e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision>
      <origin xyz="-0.017 0 0.023" rpy="0 0 0"/>
      <geometry><box size="0.0685 0.02 0.046"/></geometry>
    </collision>
  </link>
  <!-- Source: jointHipRX, at the yaw joint (roll, pitch and yaw axes meet in one point). -->
  <joint name="r_hip_roll" type="revolute">
    <parent link="r_hip_yaw_link"/>
    <child link="r_hip_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" effort="2" velocity="10"/>
  </joint>
  <link name="r_hip_roll_link">
    <!-- hipCylinderRX (massless) + hipMotorRF + hipMotorRB: two 0.058 kg motor boxes (source),
         merged: 0.116 kg, centre of mass between the boxes, parallel-axis inertia. -->
    <inertial>
      <origin xyz="-0.01575 0 -0.01225" rpy="0 0 0"/>
      <mass value="0.116"/>
      <inertia ixx="3.041e-5" iyy="5.919e-5" izz="4.78e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.01225" rpy="0 0 0"/>
      <geometry><box size="0.0285 0.034 0.0465"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.0315 0 -0.01225" rpy="0 0 0"/>
      <geometry><box size="0.034 0.0285 0.0465"/></geometry>
    </collision>
  </link>
  <!-- Source: jointHipRY, at the roll joint. -->
  <joint name="r_hip_pitch" type="revolute">
    <parent link="r_hip_roll_link"/>
    <child link="r_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="2" velocity="10"/>
  </joint>
  <link name="r_thigh">
    <!-- hipCylinderRY (massless) + legUpR: 0.03 kg plate 0.02 x 0.04 x 0.11 (source). -->
    <inertial>
      <origin xyz="0 0 -0.055" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="3.425e-5" iyy="3.125e-5" izz="5e-6" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- The plate, its top 5 mm below the hip axis (the source's starts at the axis, so its corners
         would dip into the hip bridge when the hip bends; PyBullet does not collide a robot with itself). -->
    <collision>
      <origin xyz="0 0 -0.0575" rpy="0 0 0"/>
      <geometry><box size="0.02 0.04 0.105"/></geometry>
    </collision>
  </link>
  <!-- Source: jointKneeRY, 0.110 m below the hip (thigh length). -->
  <joint name="r_knee" type="revolute">
    <parent link="r_thigh"/>
    <child link="r_shank"/>
    <origin xyz="0 0 -0.11" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="2" velocity="10"/>
  </joint>
  <link name="r_shank">
    <!-- kneeCylinderRY (massless) + kneeMotorR (0.058 kg) + legDownR (0.03 kg plate) (source), merged: 0.088 kg. -->
    <inertial>
      <origin xyz="0 0 -0.0331733" rpy="0 0 0"/>
      <mass value="0.088"/>
      <inertia ixx="0.0001068" iyy="0.0001055" izz="1.451e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.01225" rpy="0 0 0"/>
      <geometry><box size="0.034 0.0285 0.0465"/></geometry>
    </collision>
    <!-- The plate, its bottom 5 mm above the ankle axis (the source's reaches the axis; see the thigh). -->
    <collision>
      <origin xyz="0 0 -0.071125" rpy="0 0 0"/>
      <geometry><box size="0.02 0.04 0.06975"/></geometry>
    </collision>
  </link>
  <!-- Source: jointankleRY, 0.110 m below the knee (shank length). -->
  <joint name="r_ankle_pitch" type="revolute">
    <parent link="r_shank"/>
    <child link="r_ankle_link"/>
    <origin xyz="0 0 -0.11" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="2" velocity="10"/>
  </joint>
  <link name="r_ankle_link">
    <!-- ankleCylinderRY (massless) + ankleMotorRF + ankleMotorRB: two 0.058 kg boxes (source), merged: 0.116 kg. -->
    <inertial>
      <origin xyz="-0.01575 0 0.01225" rpy="0 0 0"/>
      <mass value="0.116"/>
      <inertia ixx="3.041e-5" iyy="5.919e-5" izz="4.78e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.01225" rpy="0 0 0"/>
      <geometry><box size="0.0285 0.034 0.0465"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.0315 0 0.01225" rpy="0 0 0"/>
      <geometry><box size="0.034 0.0285 0.0465"/></geometry>
    </collision>
  </link>
  <!-- Source: jointankleRX, at the ankle pitch joint. -->
  <joint name="r_ankle_roll" type="revolute">
    <parent link="r_ankle_link"/>
    <child link="r_foot"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" effort="2" velocity="10"/>
  </joint>
  <link name="r_foot">
    <!-- ankleCylinderRX (massless) + footBridgeR (0.009 kg) + footR (0.025 kg) (source), merged: 0.034 kg. -->
    <inertial>
      <origin xyz="-0.0045 0 -0.0180147" rpy="0 0 0"/>
      <mass value="0.034"/>
      <inertia ixx="7.183e-6" iyy="2.794e-5" izz="3.177e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- footBridgeR (source). -->
    <collision>
      <origin xyz="-0.017 0 -0.0125" rpy="0 0 0"/>
      <geometry><box size="0.0685 0.02 0.025"/></geometry>
    </collision>
    <!-- The sole: the source's foot collision box 0.10 x 0.05 x 0.02, centre 0.02 below the ankle,
         so its bottom is 0.030 below the ankle. -->
    <collision>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><box size="0.1 0.05 0.02"/></geometry>
    </collision>
  </link>
  <!-- Force pads (rnnc addition): 10 x 10 x 4 mm at the sole box's corners, their bottoms 2 mm below
       the box's bottom (z = -0.032), so that on flat ground only the pads touch. -->
  <rnnc:pad name="r_pad_fl" foot="r" link="r_foot" xyz="0.045 0.02 -0.032" size="0.01 0.01 0.004"/>
  <rnnc:pad name="r_pad_fr" foot="r" link="r_foot" xyz="0.045 -0.02 -0.032" size="0.01 0.01 0.004"/>
  <rnnc:pad name="r_pad_rl" foot="r" link="r_foot" xyz="-0.045 0.02 -0.032" size="0.01 0.01 0.004"/>
  <rnnc:pad name="r_pad_rr" foot="r" link="r_foot" xyz="-0.045 -0.02 -0.032" size="0.01 0.01 0.004"/>

  <!-- ================================================================== servos and posture -->
  <!-- Effort 2 N·m and velocity 10 rad/s (the joint <limit>s above): the seed's motorController drives
       these joints with PyBullet POSITION_CONTROL at force 1.5–2 N·m and maxVelocity 5–10 rad/s
       (robots.md §3.2), the torque of an AX-12-class servo; the URDF's own effort 10 is a placeholder
       that no servo of this size has. We take the top of both ranges, so that the servos are no weaker
       than in any of the seed's demos.
       kp 20 N·m/rad: the torque limit is reached at an error of 0.1 rad, like the Bioloid's AX-12
       model, and it is the gain of the indicative rapier benchmark that marched this biped in place
       (robots.md §4.7). kd 0.5 N·m·s/rad: the benchmark's too; for a leg swinging about the hip
       (I ≈ 8.9e-3 kg·m²) critical damping is 2·sqrt(kp·I) ≈ 0.84, so ζ ≈ 0.6. Goals are
       continuous: quantum and deadband 0. These are rnnc's choices, not the source's (PyBullet's
       gains are not in N·m/rad). -->
  <rnnc:servo joint="*" kp="20" kd="0.5" quantum="0" deadband="0"/>

  <!-- A slight crouch, a = 0.25 rad: hip_pitch = -a, knee = 2a, ankle_pitch = -a keeps the soles flat.
       The waist frame is then 0.298 m above the ground (0.305 m with straight legs). -->
  <rnnc:initial joint="l_hip_pitch" angle="-0.25"/>
  <rnnc:initial joint="l_knee" angle="0.5"/>
  <rnnc:initial joint="l_ankle_pitch" angle="-0.25"/>
  <rnnc:initial joint="r_hip_pitch" angle="-0.25"/>
  <rnnc:initial joint="r_knee" angle="0.5"/>
  <rnnc:initial joint="r_ankle_pitch" angle="-0.25"/>
</robot>
