"""Builders of ROS 2 message bodies (plain dicts in the field layout of the .msg files) from our records."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from logs.records import (
    GraspPlanRecord,
    PieceTrack,
    PlacedPiece,
    PlacementDecision,
    Pose,
    Transform,
    TreeNodeInfo,
    WorldSnapshot,
)

Msg = dict[str, Any]

# One colour per Soma piece letter (RGBA, 0..1), so markers and plots agree.
PIECE_COLORS: dict[str, tuple[float, float, float, float]] = {
    "V": (0.90, 0.30, 0.25, 1.0),
    "L": (0.95, 0.65, 0.15, 1.0),
    "T": (0.95, 0.90, 0.25, 1.0),
    "Z": (0.35, 0.75, 0.35, 1.0),
    "A": (0.25, 0.55, 0.90, 1.0),
    "B": (0.55, 0.35, 0.85, 1.0),
    "P": (0.85, 0.40, 0.70, 1.0),
}
_OTHER_COLOR = (0.6, 0.6, 0.6, 1.0)


def stamp(ns: int) -> Msg:
    """builtin_interfaces/Time from integer nanoseconds."""
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def header(ns: int, frame_id: str = "") -> Msg:
    """std_msgs/Header."""
    return {"stamp": stamp(ns), "frame_id": frame_id}


def pose(p: Pose) -> Msg:
    """geometry_msgs/Pose."""
    x, y, z = p.position
    qx, qy, qz, qw = p.orientation
    return {"position": {"x": x, "y": y, "z": z}, "orientation": {"x": qx, "y": qy, "z": qz, "w": qw}}


def key_values(values: Mapping[str, Any]) -> list[Msg]:
    """soma_msgs/KeyValue[] with every value printed as text."""
    return [{"key": str(k), "value": v if isinstance(v, str) else repr(v)} for k, v in values.items()]


def joint_state(ns: int, names: Sequence[str], positions: Sequence[float],
                velocities: Sequence[float] | None, efforts: Sequence[float] | None) -> Msg:
    """sensor_msgs/JointState."""
    return {
        "header": header(ns),
        "name": list(names),
        "position": [float(v) for v in positions],
        "velocity": [float(v) for v in velocities] if velocities is not None else [],
        "effort": [float(v) for v in efforts] if efforts is not None else [],
    }


def tf_message(ns: int, transforms: Iterable[Transform]) -> Msg:
    """tf2_msgs/TFMessage."""
    out = []
    for t in transforms:
        x, y, z = t.translation
        qx, qy, qz, qw = t.rotation
        out.append({
            "header": header(ns, t.parent),
            "child_frame_id": t.child,
            "transform": {"translation": {"x": x, "y": y, "z": z},
                          "rotation": {"x": qx, "y": qy, "z": qz, "w": qw}},
        })
    return {"transforms": out}


def string_msg(text: str) -> Msg:
    """std_msgs/String."""
    return {"data": text}


def raw_image(ns: int, frame_id: str, pixels: np.ndarray) -> Msg:
    """sensor_msgs/Image from an HxWx3 uint8 RGB array or an HxW uint16 (mm) / float32 (m) depth array."""
    if pixels.ndim == 3 and pixels.shape[2] == 3 and pixels.dtype == np.uint8:
        encoding, step = "rgb8", pixels.shape[1] * 3
    elif pixels.ndim == 2 and pixels.dtype == np.uint16:
        encoding, step = "16UC1", pixels.shape[1] * 2
    elif pixels.ndim == 2 and pixels.dtype == np.float32:
        encoding, step = "32FC1", pixels.shape[1] * 4
    else:
        raise ValueError(f"unsupported image array {pixels.dtype} {pixels.shape}; expected HxWx3 uint8 or HxW "
                         "uint16/float32")
    return {
        "header": header(ns, frame_id),
        "height": int(pixels.shape[0]),
        "width": int(pixels.shape[1]),
        "encoding": encoding,
        "is_bigendian": 0,
        "step": step,
        "data": np.ascontiguousarray(pixels).astype(pixels.dtype.newbyteorder("<"), copy=False).tobytes(),
    }


def depth_to_mm(depth_m: np.ndarray) -> np.ndarray:
    """Depth in metres (float, NaN/inf/<=0 invalid) to the ROS 16UC1 convention: millimetres, 0 = invalid."""
    mm = np.asarray(depth_m, dtype=np.float32) * np.float32(1000.0)
    mm[~np.isfinite(mm)] = 0.0
    np.clip(mm, 0.0, 65535.0, out=mm)
    return np.rint(mm, out=mm).astype(np.uint16)


def compressed_image(ns: int, frame_id: str, rgb: np.ndarray, fmt: str, jpeg_quality: int) -> Msg:
    """sensor_msgs/CompressedImage of an RGB array, JPEG or PNG encoded with OpenCV."""
    import cv2  # lazy: only runs with images

    bgr = cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2BGR)
    if fmt == "jpeg":
        ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
    elif fmt == "png":
        ok, buf = cv2.imencode(".png", bgr)
    else:
        raise ValueError(f"unknown image format {fmt!r}; expected jpeg, png or raw")
    if not ok:
        raise ValueError(f"OpenCV could not encode a {rgb.shape} image as {fmt}")
    return {"header": header(ns, frame_id), "format": fmt, "data": buf.tobytes()}


def camera_info(ns: int, frame_id: str, width: int, height: int, fx: float, fy: float,
                cx: float, cy: float) -> Msg:
    """sensor_msgs/CameraInfo for an undistorted pinhole camera."""
    return {
        "header": header(ns, frame_id),
        "height": int(height),
        "width": int(width),
        "distortion_model": "plumb_bob",
        "d": [0.0] * 5,
        "k": [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
        "r": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        "p": [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
        "binning_x": 0,
        "binning_y": 0,
        "roi": {"x_offset": 0, "y_offset": 0, "height": 0, "width": 0, "do_rectify": False},
    }


_FLOAT32 = 7  # sensor_msgs/PointField FLOAT32


def point_cloud(ns: int, frame_id: str, points: np.ndarray) -> Msg:
    """sensor_msgs/PointCloud2 of an Nx3 array of points (m) as unordered float32 x, y, z."""
    pts = np.ascontiguousarray(np.asarray(points, dtype="<f4").reshape(-1, 3))
    fields = [{"name": n, "offset": 4 * i, "datatype": _FLOAT32, "count": 1} for i, n in enumerate("xyz")]
    return {
        "header": header(ns, frame_id),
        "height": 1,
        "width": int(pts.shape[0]),
        "fields": fields,
        "is_bigendian": False,
        "point_step": 12,
        "row_step": 12 * int(pts.shape[0]),
        "data": pts.tobytes(),
        "is_dense": bool(np.isfinite(pts).all()),
    }


def assembly_markers(ns: int, frame_id: str, placed: Sequence[PlacedPiece], cube_size: float,
                     origin: tuple[float, float, float]) -> Msg:
    """visualization_msgs/MarkerArray: a DELETEALL, then one CUBE per placed cell coloured by its piece."""
    markers: list[Msg] = [{"header": header(ns, frame_id), "ns": "assembly", "id": 0, "action": 3}]
    marker_id = 1
    for piece in placed:
        r, g, b, a = PIECE_COLORS.get(piece.piece, _OTHER_COLOR)
        for cell in piece.cells:
            centre = tuple(origin[i] + (cell[i] + 0.5) * cube_size for i in range(3))
            markers.append({
                "header": header(ns, frame_id),
                "ns": "assembly",
                "id": marker_id,
                "type": 1,  # CUBE
                "action": 0,  # ADD
                "pose": pose(Pose(position=centre)),  # type: ignore[arg-type]
                "scale": {"x": cube_size * 0.98, "y": cube_size * 0.98, "z": cube_size * 0.98},
                "color": {"r": r, "g": g, "b": b, "a": a},
                "text": piece.piece,
            })
            marker_id += 1
    return {"markers": markers}


def rosout(ns: int, level: int, name: str, text: str, file: str = "", function: str = "",
           line: int = 0) -> Msg:
    """rcl_interfaces/Log."""
    return {"stamp": stamp(ns), "level": level, "name": name, "msg": text, "file": file,
            "function": function, "line": line}


def tree_structure(ns: int, tree_name: str, nodes: Iterable[TreeNodeInfo]) -> Msg:
    """soma_msgs/TreeStructure."""
    return {
        "stamp": stamp(ns),
        "tree_name": tree_name,
        "nodes": [{"id": n.id, "parent_id": -1 if n.parent_id is None else n.parent_id, "name": n.name,
                   "path": n.path, "type": n.type, "kind": n.kind, "params": key_values(n.params)} for n in nodes],
    }


def node_status(ns: int, node_id: int, path: str, old: str, new: str) -> Msg:
    """soma_msgs/NodeStatus."""
    return {"stamp": stamp(ns), "node_id": node_id, "path": path, "old_status": old, "new_status": new}


def tick(ns: int, number: int, status: str) -> Msg:
    """soma_msgs/Tick."""
    return {"stamp": stamp(ns), "tick": number, "status": status}


def _flat_cells(cells: Iterable[tuple[int, int, int]]) -> list[int]:
    return [int(v) for cell in cells for v in cell]


def _track(t: PieceTrack) -> Msg:
    cov = [float(v) for v in t.covariance]
    if len(cov) != 36:
        raise ValueError(f"piece {t.piece}: covariance has {len(cov)} values, expected 36 (6x6 row-major)")
    return {"piece": t.piece, "state": t.state, "pose": pose(t.pose), "covariance": cov,
            "last_seen": float(t.last_seen)}


def world_snapshot(ns: int, snap: WorldSnapshot) -> Msg:
    """soma_msgs/WorldSnapshot."""
    return {
        "stamp": stamp(ns),
        "target_figure": snap.target_figure,
        "target_cells": _flat_cells(snap.target_cells),
        "placed": [{"piece": p.piece, "orientation": p.orientation, "cells": _flat_cells(p.cells)}
                   for p in snap.placed],
        "pieces": [_track(t) for t in snap.pieces],
        "entries": key_values(snap.entries),
    }


def placement(ns: int, d: PlacementDecision) -> Msg:
    """soma_msgs/Placement."""
    return {
        "stamp": stamp(ns),
        "piece": d.piece,
        "orientation": int(d.orientation),
        "cell": [int(v) for v in d.cell],
        "source": d.source,
        "action": int(d.action),
        "q_value": float(d.q_value),
        "mask_size": int(d.mask_size),
        "candidate_actions": [int(a) for a, _ in d.candidates],
        "candidate_q_values": [float(q) for _, q in d.candidates],
    }


def grasp_plan(ns: int, g: GraspPlanRecord) -> Msg:
    """soma_msgs/GraspPlan."""
    return {
        "stamp": stamp(ns),
        "piece": g.piece,
        "kind": g.kind,
        "feasible": bool(g.feasible),
        "reason": g.reason,
        "pick_pose": pose(g.pick_pose),
        "place_pose": pose(g.place_pose),
        "grasp_width": float(g.grasp_width),
        "joint_names": list(g.joint_names),
        "joint_waypoints": [float(v) for row in g.waypoints for v in row],
        "waypoint_times": [float(v) for v in g.waypoint_times],
    }


def fault(ns: int, name: str, target: str, params: Mapping[str, Any], detail: str) -> Msg:
    """soma_msgs/Fault."""
    return {"stamp": stamp(ns), "fault": name, "target": target, "params": key_values(params), "detail": detail}


def failure(ns: int, category: str, kind: str, source: str, message: str, piece: str | None) -> Msg:
    """soma_msgs/Failure."""
    return {"stamp": stamp(ns), "category": category, "kind": kind, "source": source, "message": message,
            "piece": piece or ""}


def run_info(ns: int, mission: str, outcome: str, detail: str, duration: float) -> Msg:
    """soma_msgs/RunInfo."""
    return {"stamp": stamp(ns), "mission": mission, "outcome": outcome, "detail": detail,
            "duration": duration if math.isfinite(duration) else 0.0}
