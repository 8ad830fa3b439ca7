# Test mission: install the camera's mounting and take one Perceive pass (the camera pipeline).
mission: perceive_only
rate_hz: 20
clock: sim
timeout_s: 60
driver: {backend: sim, seed: 11, perception: camera}
world: {figure: cube}
tree:
  Sequence:
    name: look_once
    children:
      - CalibrateHandEye: {name: extrinsics}
      - Perceive: {name: look, search: false}
