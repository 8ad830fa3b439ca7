<?xml version="1.0"?>
<!-- Soma BT's own model of the Doosan M0609 with an OnRobot RG2 gripper and a RealSense D435i wrist camera.
     Kinematics written from shared/reference/m0609/facts.md (joint origins, axes, limits as in the vendor URDF,
     including its rounded 1.571 for pi/2 so that FK matches the vendor model). Collision shapes are primitives
     (cylinders and boxes around the kinematic skeleton) for python-fcl; no meshes.
     RG2: TCP 0.195 m from the flange face between the finger pads; fingers close along the flange x axis;
     each finger joint is the half opening (0 - 0.055 m, stroke 0 - 110 mm). The housing's long side (149 mm)
     lies along the closing axis, as on the real RG2 (213 x 149 x 36 mm). -->
<robot name="m0609_rg2">
  <link name="base_link">
    <inertial><mass value="3.18"/><origin xyz="-2.8e-05 -0.006045 0.038403"/>
      <inertia ixx="0.017789" ixy="0" ixz="0" iyy="0.011135" iyz="0" izz="0.020054"/></inertial>
    <collision><origin xyz="0 0 0.065" rpy="0 0 0"/><geometry><cylinder radius="0.09" length="0.13"/></geometry></collision>
  </link>
  <joint name="joint_1" type="revolute">
    <parent link="base_link"/><child link="link_1"/>
    <origin xyz="0 0 0.1345" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" velocity="2.618" effort="163"/>
  </joint>
  <link name="link_1">
    <inertial><mass value="5.02"/><origin xyz="7.2e-05 0.036227 -0.003417"/>
      <inertia ixx="0.026195" ixy="0" ixz="0" iyy="0.016899" iyz="0" izz="0.022944"/></inertial>
    <collision><origin xyz="0 0.02 0" rpy="1.5708 0 0"/><geometry><cylinder radius="0.075" length="0.17"/></geometry></collision>
  </link>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/><child link="link_2"/>
    <origin xyz="0 0.0062 0" rpy="0 -1.571 -1.571"/><axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" velocity="2.618" effort="163"/>
  </joint>
  <link name="link_2">
    <inertial><mass value="8.04"/><origin xyz="0.20447 2.6e-05 0.16005"/>
      <inertia ixx="0.026743" ixy="0" ixz="0" iyy="0.30084" iyz="0" izz="0.29898"/></inertial>
    <collision><origin xyz="0.2055 0 0" rpy="0 0 0"/><geometry><box size="0.27 0.09 0.09"/></geometry></collision>
  </link>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/><child link="link_3"/>
    <origin xyz="0.411 0 0" rpy="0 0 1.571"/><axis xyz="0 0 1"/>
    <limit lower="-2.618" upper="2.618" velocity="3.1416" effort="96"/>
  </joint>
  <link name="link_3">
    <inertial><mass value="3.6"/><origin xyz="-2.2e-05 -0.006867 0.043445"/>
      <inertia ixx="0.018342" ixy="0" ixz="0" iyy="0.018239" iyz="0" izz="0.01326"/></inertial>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.065" length="0.15"/></geometry></collision>
    <collision><origin xyz="0 -0.17 0" rpy="0 0 0"/><geometry><box size="0.08 0.2 0.08"/></geometry></collision>
  </link>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/><child link="link_4"/>
    <origin xyz="0 -0.368 0" rpy="1.571 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" velocity="3.927" effort="50"/>
  </joint>
  <link name="link_4">
    <inertial><mass value="3.57"/><origin xyz="4e-05 0.097079 -0.10981"/>
      <inertia ixx="0.08035" ixy="0" ixz="0" iyy="0.066005" iyz="0" izz="0.029763"/></inertial>
    <collision><origin xyz="0 0 -0.06" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.06"/></geometry></collision>
  </link>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/><child link="link_5"/>
    <origin xyz="0 0 0" rpy="-1.571 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" velocity="3.927" effort="50"/>
  </joint>
  <link name="link_5">
    <inertial><mass value="2.83"/><origin xyz="-6.8e-05 0.003827 0.031969"/>
      <inertia ixx="0.014275" ixy="0" ixz="0" iyy="0.012569" iyz="0" izz="0.0085318"/></inertial>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.11"/></geometry></collision>
  </link>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/><child link="link_6"/>
    <origin xyz="0 -0.121 0" rpy="1.571 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" velocity="3.927" effort="50"/>
  </joint>
  <link name="link_6">
    <inertial><mass value="1.16"/><origin xyz="-3e-05 -4.5e-05 -0.0539"/>
      <inertia ixx="0.0080226" ixy="0" ixz="0" iyy="0.0053992" iyz="0" izz="0.0053912"/></inertial>
    <collision><origin xyz="0 0 -0.025" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.05"/></geometry></collision>
  </link>
  <!-- RG2 housing: flange face to 0.140 m along the flange z axis. -->
  <joint name="rg2_mount" type="fixed">
    <parent link="link_6"/><child link="rg2_body"/><origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="rg2_body">
    <inertial><mass value="0.78"/><origin xyz="0 0 0.07"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <collision><origin xyz="0 0 0.07" rpy="0 0 0"/><geometry><box size="0.149 0.036 0.140"/></geometry></collision>
  </link>
  <!-- Finger boxes 10 x 20 x 45 mm; the 20 mm pad at the tip is centred on the TCP height. -->
  <joint name="rg2_finger_left_joint" type="prismatic">
    <parent link="rg2_body"/><child link="rg2_finger_left"/>
    <origin xyz="0 0 0.1825" rpy="0 0 0"/><axis xyz="-1 0 0"/>
    <limit lower="0" upper="0.055" velocity="0.2" effort="40"/>
  </joint>
  <link name="rg2_finger_left">
    <inertial><mass value="0.02"/><origin xyz="-0.005 0 0"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
    <collision><origin xyz="-0.005 0 0" rpy="0 0 0"/><geometry><box size="0.010 0.020 0.045"/></geometry></collision>
  </link>
  <joint name="rg2_finger_right_joint" type="prismatic">
    <parent link="rg2_body"/><child link="rg2_finger_right"/>
    <origin xyz="0 0 0.1825" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.055" velocity="0.2" effort="40"/>
  </joint>
  <link name="rg2_finger_right">
    <inertial><mass value="0.02"/><origin xyz="0.005 0 0"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
    <collision><origin xyz="0.005 0 0" rpy="0 0 0"/><geometry><box size="0.010 0.020 0.045"/></geometry></collision>
  </link>
  <joint name="tcp_joint" type="fixed">
    <parent link="link_6"/><child link="tcp"/><origin xyz="0 0 0.195" rpy="0 0 0"/>
  </joint>
  <link name="tcp"/>
  <!-- D435i (90 x 25 x 25 mm) beside the RG2 housing; its optical z looks along the flange z axis. -->
  <joint name="camera_mount" type="fixed">
    <parent link="link_6"/><child link="camera_link"/><origin xyz="0 -0.075 0.030" rpy="0 0 0"/>
  </joint>
  <link name="camera_link">
    <inertial><mass value="0.072"/><origin xyz="0 0 0"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.090 0.025 0.025"/></geometry></collision>
  </link>
</robot>
