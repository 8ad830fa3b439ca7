# Any Soma figure as the target: a shipped name (soma figure list) or a figure YAML file. The skills and the
# tree are the cube's, unchanged; the DQN is trained on the cube only, so the exact planner chooses.
mission: assemble_figure
description: Assemble a Soma figure (default the staircase) with the cube's skills.
rate_hz: 20
clock: sim
timeout_s: 900
include: lib/assembly.yaml

driver:
  backend: sim
  seed: 7
  randomize: true
  perception: camera  # the wrist camera pipeline (ground_truth is the TEST-ONLY oracle of trees/wiring.py)
world:
  figure: steps  # or a path such as ../../world_model/puzzle/figures/tower.yaml
policy:
  chooser: exact
log:
  path: runs/assemble_figure_seed{seed}.mcap
  camera_hz: 0.0

tree:
  Assemble: {name: assemble, autoremap: true}
