"""Perception for the Soma cell: camera and hand-eye calibration, RGB-D cleanup, piece detection,
identification and 6-D pose, multi-view registration into the world model's map, and assembly verification.

Pure algorithms on numpy arrays (BT nodes wrap them thinly). Choices made here, each for one reason:
- Pieces are identified by geometry, not by a learned detector: their shapes are known exactly and no model
  weights can be downloaded. A segment is quantised onto its own cube lattice as column heights seen from
  above and matched against every orientation of every piece; ambiguities are settled by registration.
- Poses come from kiss-icp's registration against a voxel map of the piece model (point-to-point with a
  robust kernel); the covariance is read from the point-to-plane normal equations at the solution.
- A piece pose is that of a model frame centred on the piece's centroid, so the symmetric equivalents of
  a pose share their position and orientation errors are measured modulo each piece's symmetry group.
- Touching pieces form one component of the voxel grid and are split by colour, or, when their colours
  match, by an exact cover of the merged column grid; every part must then be explained by one piece.
  What cannot be explained is reported as unexplained, not guessed.
- Nothing here reads simulator ground truth: inputs are depth, colour, intrinsics and camera poses.
"""
