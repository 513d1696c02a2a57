<?xml version="1.0"?>
<!--
  uvms.urdf: a work-class UVMS of dualarm_alloc, two 6-joint arms on a RexROV-class vehicle.

  Kinematics and statics only need the joints, frames and effort limits; the masses and
  inertias are what the dynamics (dualarm_alloc.dynamics, through Pinocchio) and MuJoCo read.

  Sources
  [V1] Vehicle: the RexROV of the UUV Simulator (github.com/uuvsimulator/uuv_simulator,
       uuv_descriptions/urdf/rexrov_base.xacro, Apache-2.0), whose "meshes and hydrodynamic
       parameters are based on the parameters and dimensions from the SF 30k":
       mass 1862.87 kg (Berg 2012, p. 28), inertia about the origin
       (525.39, 794.20, 691.23; 1.44, 33.41, 2.6) kg m^2, hull 2.56 m x 1.50 m x 1.60 m
       (its collision plates). V. Berg, "Development and Commissioning of a DP system for
       ROV SF 30k", MSc thesis, NTNU, 2012; F. Dukan, "ROV Motion Control Systems", PhD
       thesis, NTNU, 2014.
  [V2] Thrusters: the eight vectored RexROV thrusters (uuv_descriptions/urdf/
       rexrov_actuators.xacro): positions and orientations in the vehicle frame, thrust
       along each thruster frame's x axis. Used by dualarm_alloc.spatial.uvms.thrusters().
  [V3] Hydrodynamics (not in this file: dualarm_alloc.hydrodynamics.Hydrodynamics.rexrov(),
       which SpatialDualArm.uvms() gives the robot): the RexROV's 6 x 6 added mass about its
       origin, its linear and quadratic damping, its volume 1.83826 m^3 and centre of
       buoyancy (0, 0, 0.3) m, from the UUV Simulator's uuv_descriptions/models/rexrov/urdf/
       rexrov.gazebo.xacro, itself from Berg 2012 (added mass p. 28, damping pp. 30-31).
  [A1] Arms: the Oberon 7 manipulator of Project DAVE (github.com/Field-Robotics-Lab/dave,
       urdf/manipulators/dave_oberon7_description/urdf/serial_arm.xacro, Apache-2.0):
       joint origins and axes of azimuth, shoulder, elbow, roll and pitch, their position
       limits and their effort limits (200, 5000, 300, 1000, 50 N m). These effort limits
       are the ones DAVE simulates with, not a manufacturer's data sheet.
       Mount on the vehicle: DAVE's rexrov_oberon7.xacro puts the arm at (1.3, -0.5, -0.615);
       the second arm is its mirror image at (1.3, +0.5, -0.615).
  [A2] Wrist rotate: the sixth joint (continuous, about the wrist's tool axis) and the
       0.20 m from it to the jaw centre are dualarm_alloc's assumptions, not from [A1];
       its effort limit is taken equal to the wrist pitch's, 50 N m.
  Thrust per thruster: no figure for the SF 30k's thrusters was found in the sources above;
  dualarm_alloc.spatial.uvms uses +-2000 N per thruster (an assumption, stated there).
-->

<robot name="uvms_rexrov_oberon7x2">
  <link name="base_link"><inertial><origin xyz="0 0 0"/><mass value="1862.87"/><inertia ixx="525.39" iyy="794.2" izz="691.23" ixy="1.44" ixz="33.41" iyz="2.6"/></inertial><collision><geometry><box size="2.56 1.50 1.60"/></geometry></collision></link>
  <!-- the right arm ([A1], mounted at (1.3, -0.5, -0.615)) -->
  <link name="right_arm/base"><inertial><origin xyz="0 0 0"/><mass value="10.0"/><inertia ixx="0.05" iyy="0.05" izz="0.05" ixy="0" ixz="0" iyz="0"/></inertial><visual><geometry><mesh filename="package://uvms_description/meshes/Base.dae"/></geometry></visual></link>
  <joint name="right_arm/mount" type="fixed"><parent link="base_link"/><child link="right_arm/base"/><origin xyz="1.3 -0.5 -0.615" rpy="0 0 0"/></joint>
  <link name="right_arm/shoulder_link"><inertial><origin xyz="0 0 0"/><mass value="8.0"/><inertia ixx="0.08" iyy="0.08" izz="0.08" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="right_arm/azimuth" type="revolute"><parent link="right_arm/base"/><child link="right_arm/shoulder_link"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-1.047197551" upper="1.047197551" effort="200" velocity="0.17"/></joint>
  <link name="right_arm/upper_arm"><inertial><origin xyz="0 0 0"/><mass value="20.0"/><inertia ixx="0.2" iyy="0.2" izz="0.2" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="right_arm/shoulder" type="revolute"><parent link="right_arm/shoulder_link"/><child link="right_arm/upper_arm"/><origin xyz="0.06955 0.00015 0.01536" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/><limit lower="-1.570796327" upper="1.570796327" effort="5000" velocity="0.17"/></joint>
  <link name="right_arm/elbow_link"><inertial><origin xyz="0 0 0"/><mass value="8.0"/><inertia ixx="0.08" iyy="0.08" izz="0.08" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="right_arm/elbow" type="revolute"><parent link="right_arm/upper_arm"/><child link="right_arm/elbow_link"/><origin xyz="0.55616 -0.01229 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-1.570796327" upper="1.047197551" effort="300" velocity="0.15"/></joint>
  <link name="right_arm/forearm"><inertial><origin xyz="0 0 0"/><mass value="12.0"/><inertia ixx="0.12000000000000002" iyy="0.12000000000000002" izz="0.12000000000000002" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="right_arm/roll" type="revolute"><parent link="right_arm/elbow_link"/><child link="right_arm/forearm"/><origin xyz="0.1349014 -0.1936267 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/><limit lower="-2.35619449" upper="2.35619449" effort="1000" velocity="0.25"/></joint>
  <link name="right_arm/wrist_link"><inertial><origin xyz="0 0 0"/><mass value="5.0"/><inertia ixx="0.05" iyy="0.05" izz="0.05" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="right_arm/pitch" type="revolute"><parent link="right_arm/forearm"/><child link="right_arm/wrist_link"/><origin xyz="0 0 0.31595760629823427" rpy="-1.5707963267948966 -1.5707963267948966 0"/><axis xyz="0 0 1"/><limit lower="-1.570796327" upper="1.570796327" effort="50" velocity="0.3"/></joint>
  <link name="right_arm/wrist_rotate_link"><inertial><origin xyz="0 0 0"/><mass value="3.0"/><inertia ixx="0.02" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="right_arm/wrist_rotate" type="continuous"><parent link="right_arm/wrist_link"/><child link="right_arm/wrist_rotate_link"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/><limit effort="50" velocity="0.5"/></joint>
  <link name="right_arm/clamp"><inertial><origin xyz="0 0 0"/><mass value="2.0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="right_arm/clamp_frame" type="fixed"><parent link="right_arm/wrist_rotate_link"/><child link="right_arm/clamp"/><origin xyz="0.20 0 0" rpy="0 0 0"/></joint>
  <link name="right_arm/jaw"><inertial><origin xyz="0 0 0"/><mass value="0.5"/><inertia ixx="0.002" iyy="0.002" izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="right_arm/jaw_joint" type="prismatic"><parent link="right_arm/wrist_rotate_link"/><child link="right_arm/jaw"/><origin xyz="0.12 0 0"/><axis xyz="0 1 0"/><limit lower="0" upper="0.1" effort="2000" velocity="0.1"/></joint>
  <!-- the left arm ([A1], mounted at (1.3, 0.5, -0.615)) -->
  <link name="left_arm/base"><inertial><origin xyz="0 0 0"/><mass value="10.0"/><inertia ixx="0.05" iyy="0.05" izz="0.05" ixy="0" ixz="0" iyz="0"/></inertial><visual><geometry><mesh filename="package://uvms_description/meshes/Base.dae"/></geometry></visual></link>
  <joint name="left_arm/mount" type="fixed"><parent link="base_link"/><child link="left_arm/base"/><origin xyz="1.3 0.5 -0.615" rpy="0 0 0"/></joint>
  <link name="left_arm/shoulder_link"><inertial><origin xyz="0 0 0"/><mass value="8.0"/><inertia ixx="0.08" iyy="0.08" izz="0.08" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="left_arm/azimuth" type="revolute"><parent link="left_arm/base"/><child link="left_arm/shoulder_link"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-1.047197551" upper="1.047197551" effort="200" velocity="0.17"/></joint>
  <link name="left_arm/upper_arm"><inertial><origin xyz="0 0 0"/><mass value="20.0"/><inertia ixx="0.2" iyy="0.2" izz="0.2" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="left_arm/shoulder" type="revolute"><parent link="left_arm/shoulder_link"/><child link="left_arm/upper_arm"/><origin xyz="0.06955 0.00015 0.01536" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/><limit lower="-1.570796327" upper="1.570796327" effort="5000" velocity="0.17"/></joint>
  <link name="left_arm/elbow_link"><inertial><origin xyz="0 0 0"/><mass value="8.0"/><inertia ixx="0.08" iyy="0.08" izz="0.08" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="left_arm/elbow" type="revolute"><parent link="left_arm/upper_arm"/><child link="left_arm/elbow_link"/><origin xyz="0.55616 -0.01229 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-1.570796327" upper="1.047197551" effort="300" velocity="0.15"/></joint>
  <link name="left_arm/forearm"><inertial><origin xyz="0 0 0"/><mass value="12.0"/><inertia ixx="0.12000000000000002" iyy="0.12000000000000002" izz="0.12000000000000002" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="left_arm/roll" type="revolute"><parent link="left_arm/elbow_link"/><child link="left_arm/forearm"/><origin xyz="0.1349014 -0.1936267 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/><limit lower="-2.35619449" upper="2.35619449" effort="1000" velocity="0.25"/></joint>
  <link name="left_arm/wrist_link"><inertial><origin xyz="0 0 0"/><mass value="5.0"/><inertia ixx="0.05" iyy="0.05" izz="0.05" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="left_arm/pitch" type="revolute"><parent link="left_arm/forearm"/><child link="left_arm/wrist_link"/><origin xyz="0 0 0.31595760629823427" rpy="-1.5707963267948966 -1.5707963267948966 0"/><axis xyz="0 0 1"/><limit lower="-1.570796327" upper="1.570796327" effort="50" velocity="0.3"/></joint>
  <link name="left_arm/wrist_rotate_link"><inertial><origin xyz="0 0 0"/><mass value="3.0"/><inertia ixx="0.02" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="left_arm/wrist_rotate" type="continuous"><parent link="left_arm/wrist_link"/><child link="left_arm/wrist_rotate_link"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/><limit effort="50" velocity="0.5"/></joint>
  <link name="left_arm/tool"><inertial><origin xyz="0 0 0"/><mass value="2.0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="left_arm/tool_frame" type="fixed"><parent link="left_arm/wrist_rotate_link"/><child link="left_arm/tool"/><origin xyz="0.20 0 0" rpy="0 0 0"/></joint>
  <link name="left_arm/jaw"><inertial><origin xyz="0 0 0"/><mass value="0.5"/><inertia ixx="0.002" iyy="0.002" izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="left_arm/jaw_joint" type="prismatic"><parent link="left_arm/wrist_rotate_link"/><child link="left_arm/jaw"/><origin xyz="0.12 0 0"/><axis xyz="0 1 0"/><limit lower="0" upper="0.1" effort="2000" velocity="0.1"/></joint>
  <!-- a camera on a fixed mount -->
  <link name="camera"><inertial><origin xyz="0 0 0"/><mass value="1.0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="camera_mount" type="fixed"><parent link="base_link"/><child link="camera"/><origin xyz="1.15 0 0.4" rpy="0 0.3 0"/></joint>
</robot>
