"""Motion planning for the M0609, as pure functions over the robot model (world_model.robot): time-scaled joint
trajectories, straight Cartesian moves, the singularity guard, regrasp planning, insertion feasibility,
runtime monitors and the pick-and-place planner that the Place skill executes."""
