"""The M0609 robot model: its URDF with the RG2 gripper and wrist camera, kinematics (placo), Doosan posx
conversions and the collision scene (python-fcl)."""
