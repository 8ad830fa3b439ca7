# Calibrate the wrist camera: drive the arm through 12 views of the chessboard beside the robot base
# (drivers/sim/calibration_board.py in simulation), calibrate the intrinsics (cv2.calibrateCamera) and the
# camera's mounting on the flange (cv2.calibrateHandEye, Tsai-Lenz, refined on the corner reprojection error),
# check it (board spread over the views, reprojection RMS), write the YAML the other missions load with
# `CalibrateHandEye: {file: runs/calibration.yaml}`, then take one look at the staging area with it.
mission: calibrate
description: Hand-eye and intrinsics calibration on the chessboard, then one look at the staging area.
rate_hz: 20
clock: sim
timeout_s: 180

driver:
  backend: sim
  seed: 0
  perception: camera
world:
  figure: cube

tree:
  Sequence:
    name: calibrate
    children:
      - WaitForCommand: {name: start, command: start}
      - CalibrateHandEye: {name: extrinsics, mode: calibrate, poses: 12, file: runs/calibration.yaml}
      - Perceive: {name: look, search: false}
