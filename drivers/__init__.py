"""Hardware interfaces (Arm, Gripper, Camera, Clock), the MuJoCo simulation backend, the ROS 2 backend,
and fault injection that wraps any backend. Drivers never import skills, trees or logs."""
