# Test mission: two Perceive passes over the same still pieces, the second without the first-look oblique view.
mission: look_twice
rate_hz: 20
clock: sim
timeout_s: 60
driver: {backend: sim, seed: 11, perception: camera}
world: {figure: cube}
tree:
  Sequence:
    children:
      - Perceive: {name: first, search: false}
      - Perceive: {name: second, search: false, first_look_obliques: false}
