"""MCAP run logs in the ROS 2 profile: the writer (an observer of engine, world model and drivers), the reader,
recovery of truncated files, and the inspection behind `soma logs`."""
