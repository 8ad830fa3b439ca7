# Test mission: calibrate, look once, then one Recover (the test books a dead end and tilts a piece first).
mission: right_tilted
rate_hz: 20
clock: sim
timeout_s: 120
driver: {backend: sim, seed: 11, perception: camera}
world: {figure: cube}
tree:
  Sequence:
    name: right_once
    children:
      - CalibrateHandEye: {name: extrinsics}
      - Perceive: {name: look, search: false}
      - Recover: {name: recover}
