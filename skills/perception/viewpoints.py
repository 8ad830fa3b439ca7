"""Where the wrist camera looks from: a top view plus oblique views around a target on the table.

The RG2 housing hides the lower part of the wrist camera's image (rows below ~250 at the simulator's mount),
so every view puts its target in the upper part of the image, pitched up about the optical x axis. The
default azimuths are those from which the M0609 reaches an oblique view of the staging area; reachability
itself is the motion planner's to check.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from skills.perception.rigid import make_transform

TARGET_PITCH = float(np.arctan2(115.0, 615.0))
REACHABLE_AZIMUTHS = (140.0, 200.0, 260.0, 320.0)
# The staging area (0.22 m deep) is as deep as the unoccluded part of one top view at 0.55 m: use two.
STAGING_TOP_OFFSETS = ((0.0, -0.05), (0.0, 0.05))


def look_at(eye, target, right_hint=(1.0, 0.0, 0.0), pitch: float = TARGET_PITCH) -> np.ndarray:
    """Optical-frame pose (x right, y down, z forward) at `eye` that sees `target` `pitch` rad above the
    image centre; `right_hint` is the base-frame direction the image's x axis should follow."""
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.asarray(right_hint, float) - np.dot(right_hint, z) * z
    x /= np.linalg.norm(x)
    aimed = np.column_stack([x, np.cross(z, x), z])
    c, s = np.cos(pitch), np.sin(pitch)
    return make_transform(aimed @ np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]]), eye)


def inspection_poses(
    target, count: int = 4, distance: float = 0.55, tilt_deg: float = 30.0,
    azimuths: Sequence[float] = REACHABLE_AZIMUTHS, top_offsets: Sequence[tuple[float, float]] = ((0.0, 0.0),),
) -> list[np.ndarray]:
    """Top views of `target` (one per x, y offset in `top_offsets`, m: an area deeper than the unoccluded part
    of one image needs two) and then views tilted by `tilt_deg` from the given azimuths (deg), `count` in all."""
    target = np.asarray(target, float)
    poses = []
    for dx, dy in top_offsets[:count]:
        spot = target + [dx, dy, 0.0]
        poses.append(look_at(spot + [0.0, 0.0, distance], spot))
    for k in range(count - len(poses)):
        a = np.radians(azimuths[k % len(azimuths)])
        d = distance * np.sin(np.radians(tilt_deg))
        eye = target + [d * np.cos(a), d * np.sin(a), distance * np.cos(np.radians(tilt_deg))]
        poses.append(look_at(eye, target, right_hint=(-np.sin(a), np.cos(a), 0.0)))
    return poses
