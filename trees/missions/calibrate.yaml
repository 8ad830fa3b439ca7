# Install the wrist camera's extrinsics and take one look at the table to check them. With `file:` the
# CalibrateHandEye node loads a calibration written by skills.perception.calibration (soma calibrate, issue 7);
# without it the camera's stored mounting is used.
mission: calibrate
description: Camera extrinsics, then one look at the staging area.
rate_hz: 20
clock: sim
timeout_s: 60

driver:
  backend: sim
  seed: 0
  perception: ground_truth
world:
  figure: cube

tree:
  Sequence:
    name: calibrate
    children:
      - WaitForCommand: {name: start, command: start}
      - CalibrateHandEye: {name: extrinsics}
      - Perceive: {name: look, search: false}
