# Test mission: install the camera's mounting and verify the assembly as the world model holds it.
mission: verify_only
rate_hz: 20
clock: sim
timeout_s: 60
driver: {backend: sim, seed: 13, perception: camera}
world: {figure: cube}
tree:
  Sequence:
    name: verify_once
    children:
      - CalibrateHandEye: {name: extrinsics}
      - Verify: {name: verify}
