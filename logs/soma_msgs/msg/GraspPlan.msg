# A grasp plan (kind: grasp) or a regrasp inserted before it (kind: regrasp).
builtin_interfaces/Time stamp
string piece
string kind
bool feasible
# Why this plan (e.g. why a regrasp was needed, or why planning failed).
string reason
geometry_msgs/Pose pick_pose
geometry_msgs/Pose place_pose
# Gripper opening at the grasp, metres.
float64 grasp_width
string[] joint_names
# Waypoints as q0[0..n), q1[0..n), ... in rad; times in seconds from the plan's start.
float64[] joint_waypoints
float64[] waypoint_times
