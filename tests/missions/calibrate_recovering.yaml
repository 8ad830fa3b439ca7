# Test mission: the shipped missions' calibration subtree alone (lib/assembly.yaml `Calibrate`), for fault tests.
mission: calibrate_recovering
rate_hz: 20
clock: sim
timeout_s: 200
include: [../../trees/missions/lib/assembly.yaml]
driver: {backend: sim, seed: 7, perception: camera}
world: {figure: cube}
policy: {chooser: exact}
tree:
  Calibrate: {name: calibrate, autoremap: true}
