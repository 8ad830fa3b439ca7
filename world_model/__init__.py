"""The shared state every node reads and writes, and the models it rests on: puzzle geometry and the exact
solver, the M0609 robot model, the collision scene, piece tracks and the point-cloud map. Imports nothing of ours."""
