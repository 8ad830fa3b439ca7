# The main job: assemble the Soma cube in simulation (tree in lib/assembly.yaml).
mission: assemble_cube
description: Assemble the 3x3x3 Soma cube from a random table layout, with recovery.
rate_hz: 20
clock: sim
timeout_s: 900
include: lib/assembly.yaml

driver:
  backend: sim
  seed: 7  # any random layout builds (pieces on the wrong face are flipped on the regrasp stand)
  randomize: true
  # camera: the wrist camera pipeline (calibrated first, see lib/assembly.yaml); ground_truth: the TEST-ONLY
  # oracle of trees/wiring.py, for tests that isolate skills from perception
  perception: camera
world:
  figure: cube
policy:
  chooser: dqn
  # The session-3 DQN (RL after DQfD pre-training): among the robot's feasible placements it ranks the
  # alternatives to its first choice well; the exhaustive-imitation default (dqn_agent.pt, exact on the MDP) does
  # not, and lowered this mission from 16/16 to 14/16 on trial seeds 10000-10015 (learned_policy/README.md).
  checkpoint: ../../learned_policy/checkpoints/dqn_agent_robot.pt
log:
  path: runs/assemble_cube_seed{seed}.mcap
  camera_hz: 0.0

tree:
  Assemble: {name: assemble, autoremap: true}
