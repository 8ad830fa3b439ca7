# One fault of each kind (drivers.faults) injected into one assembly; the tree recovers from each. Faults
# fire on driver events (the n-th grip, capture, arm command...) or at a clock time. The capture faults count
# from the first grip: counted from the start they all fell inside the hand-eye calibration's views.
mission: faults_demo
description: The cube assembly with eleven injected faults, one of each kind.
rate_hz: 20
clock: sim
timeout_s: 1200
include: lib/assembly.yaml

driver:
  backend: sim
  seed: 7
  perception: camera  # the wrist camera pipeline, calibrated first (lib/assembly.yaml)
world:
  figure: cube
policy:
  chooser: dqn
log:
  path: runs/faults_demo_seed{seed}.mcap
  camera_hz: 0.0
faults:
  - {when: {event: capture, count: 1, after: grip}, fault: camera_blackout}
  - {when: {event: grip, count: 1}, fault: failed_grasp}
  - {when: {event: transport, count: 5, delay: 0.3}, fault: grasp_slip}  # counts 3-4 fell where the slip was absorbed or cascaded
  - {when: {event: capture, count: 3, after: grip}, fault: missed_detection}
  - {when: {event: capture, count: 6, after: grip}, fault: swapped_detection}
  - {when: {event: capture, count: 9, after: grip}, fault: pose_noise}
  - {when: {event: move_joint, count: 16}, fault: ik_error}  # the first pick's approach, after the first look's two views
  - {when: {event: move_joint, count: 26}, fault: driver_error}
  - {when: {event: move_joint, count: 34}, fault: arm_timeout, params: {duration: 3.0}}
  - {when: 60.0, fault: knocked_piece}
  - {when: {event: move_joint, count: 44}, fault: operator_stop, params: {duration: 4.0}}

tree:
  Assemble: {name: assemble, autoremap: true}
