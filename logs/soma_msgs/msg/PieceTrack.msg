# The filtered belief about one piece. state: on_table, in_gripper, placed, lost.
string piece
string state
geometry_msgs/Pose pose
# Row-major 6x6 covariance of (x, y, z, rot x, rot y, rot z) in m and rad.
float64[36] covariance
# Clock time of the last detection, seconds since the run started; -1 if never seen.
float64 last_seen
