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
log:
  path: runs/assemble_cube_seed{seed}.mcap
  camera_hz: 0.0

tree:
  Assemble: {name: assemble, autoremap: true}
