# Test mission: one Perceive pass with the camera's stored mounting, from wherever the arm is.
mission: look_from_low
rate_hz: 20
clock: sim
timeout_s: 30
driver: {backend: sim, seed: 11, perception: camera}
world: {figure: cube}
tree:
  Perceive: {name: look, search: false}
