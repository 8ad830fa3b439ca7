"""Soma puzzle geometry: the seven pieces, the 24 proper rotations, orientations, placements in a target
figure, the exact-cover solver and executable assembly orders. Pure Python + numpy."""
