"""Collision scene of the cell with python-fcl: arm links, RG2 fingers and housing, camera, table, fixture,
pieces on the table, the assembly so far and the piece in hand; self-collision between non-adjacent parts.

Coarse to fine: every robot primitive gets a world AABB (a few numpy ops for all of them); only pairs whose
AABBs overlap go to fcl. The smallest AABB gap is also a lower bound on the true clearance, which lets path
checks certify whole intervals (conservative advancement) and sample finely only where the arm is close.
Obstacles are axis-aligned boxes (cubes, table, fixture): every obstacle in this cell is one.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import fcl
import numpy as np

from world_model.cell_layout import DEFAULT_LAYOUT, CellLayout
from world_model.robot.kinematics import URDF_PATH, M0609Kinematics

# Largest distance of any moving collision primitive, or of a held piece, from the chain of link origins
# link_2 ... link_6 -> TCP (the elbow cylinder's corner, 0.099 m, is the largest; tested).
SKELETON_REACH = 0.11

# A placed or held cube is shrunk by this much on every side so that face contact is not collision.
CUBE_CONTACT_SLACK = 0.0005

# Pairs of parts whose self-collision is checked; adjacent links (always touching at their joint) are not.
_ARM = ("base_link", "link_1", "link_2", "link_3", "link_4", "link_5", "link_6")
_TOOL = ("rg2_body", "rg2_finger_left", "rg2_finger_right", "camera_link")
_SELF_PAIRS: tuple[tuple[str, str], ...] = tuple(
    [(a, b) for a in ("base_link", "link_1") for b in ("link_3", "link_4", "link_5", "link_6", *_TOOL, "held")]
    + [("link_2", b) for b in ("link_4", "link_5", "link_6", *_TOOL, "held")]
    + [("link_3", b) for b in ("link_6", *_TOOL, "held")]
    + [("link_4", b) for b in (*_TOOL, "held")]
)


def _origin(element: ET.Element | None) -> np.ndarray:
    pose = np.eye(4)
    if element is None:
        return pose
    xyz = [float(v) for v in element.get("xyz", "0 0 0").split()]
    roll, pitch, yaw = (float(v) for v in element.get("rpy", "0 0 0").split())
    cr, sr, cp, sp, cy, sy = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw), math.sin(yaw)
    pose[:3, :3] = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    pose[:3, 3] = xyz
    return pose


@dataclass(frozen=True, slots=True)
class Primitive:
    """One collision shape of a robot link: a box (full sizes) or a cylinder (radius, length) at `origin`."""

    link: str
    shape: str
    size: tuple[float, ...]
    origin: np.ndarray = field(compare=False)

    def geometry(self) -> fcl.CollisionGeometry:
        """The fcl geometry of this shape."""
        if self.shape == "box":
            return fcl.Box(*self.size)
        return fcl.Cylinder(*self.size)

    def half_extents_local(self) -> np.ndarray:
        """Half extents along the shape's own axes (a cylinder's box hull)."""
        if self.shape == "box":
            return np.asarray(self.size) / 2.0
        radius, length = self.size
        return np.array([radius, radius, length / 2.0])


def robot_primitives(urdf_path: Path = URDF_PATH) -> tuple[Primitive, ...]:
    """Every box and cylinder collision shape in the URDF, with its link and local pose."""
    found: list[Primitive] = []
    for link in ET.parse(urdf_path).getroot().iter("link"):
        for collision in link.iter("collision"):
            geometry = collision.find("geometry")
            box, cylinder = geometry.find("box"), geometry.find("cylinder")
            origin = _origin(collision.find("origin"))
            if box is not None:
                size = tuple(float(v) for v in box.get("size").split())
                found.append(Primitive(link.get("name"), "box", size, origin))
            elif cylinder is not None:
                size = (float(cylinder.get("radius")), float(cylinder.get("length")))
                found.append(Primitive(link.get("name"), "cylinder", size, origin))
    return tuple(found)


@dataclass(frozen=True, slots=True)
class Obstacle:
    """A box in the cell: name, group ('table', 'fixture', 'assembly', 'piece:<id>'), centre, half extents
    along its own axes, and its rotation (identity: axis-aligned)."""

    name: str
    group: str
    center: tuple[float, float, float]
    half: tuple[float, float, float]
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3), compare=False)

    def aabb_half(self) -> np.ndarray:
        """Half extents of the world-axis-aligned box around it."""
        return np.abs(self.rotation) @ np.asarray(self.half)


@dataclass(frozen=True, slots=True)
class CubeSet:
    """The cubes of one piece: their centres (m) and the piece's rotation (a piece on the table is yawed)."""

    centers: np.ndarray
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))


@dataclass(frozen=True, slots=True)
class Contact:
    """A colliding pair: a robot part (link name or 'held') and an obstacle name or another robot part."""

    part: str
    other: str


@dataclass(frozen=True, slots=True)
class PathCheck:
    """Result of checking a path: collision-free or the first contact, and how many exact checks it took."""

    free: bool
    contacts: tuple[Contact, ...]
    at_index: int | None
    checks: int


def cube_obstacles(centers, size: float, group: str, slack: float = CUBE_CONTACT_SLACK,
                   rotation: np.ndarray | None = None) -> list[Obstacle]:
    """Unit cubes at the given centres (turned by `rotation`) as obstacles, shrunk by `slack` so that face
    contact is free."""
    half = size / 2.0 - slack
    rot = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
    return [Obstacle(f"{group}[{i}]", group, tuple(float(v) for v in c), (half, half, half), rot)
            for i, c in enumerate(centers)]


def layout_obstacles(layout: CellLayout = DEFAULT_LAYOUT) -> list[Obstacle]:
    """The table top (z <= table_height) and the L-shaped fixture at the assembly corner."""
    tx, ty = layout.table_size
    top = layout.table_height
    s, t, h = layout.cube_size, layout.fixture_thickness, layout.fixture_height
    ox, oy, oz = layout.assembly_origin
    return [
        Obstacle("table", "table", (0.0, 0.0, top - 0.025), (tx / 2, ty / 2, 0.025)),
        Obstacle("fixture_x", "fixture", (ox - t / 2, oy + (3 * s - t) / 2, top + h / 2), (t / 2, (3 * s + t) / 2, h / 2)),
        Obstacle("fixture_y", "fixture", (ox + 3 * s / 2, oy - t / 2, top + h / 2), (3 * s / 2, t / 2, h / 2)),
    ]


class CollisionScene:
    """The robot's primitives against the cell's obstacles, plus self-collision, at any configuration."""

    def __init__(self, kinematics: M0609Kinematics, layout: CellLayout = DEFAULT_LAYOUT) -> None:
        self.kin = kinematics
        self.layout = layout
        self.primitives = robot_primitives()
        self._frames = tuple(dict.fromkeys(p.link for p in self.primitives))
        self._frame_of = np.array([self._frames.index(p.link) for p in self.primitives])
        self._joint_frame_rows = [self._frames.index(f"link_{i}") for i in range(1, 7)]
        self._upper_tri = np.tril(np.ones((6, 6), dtype=bool), -1)
        self._robot_objects = [fcl.CollisionObject(p.geometry(), fcl.Transform()) for p in self.primitives]
        self._half_local = np.array([p.half_extents_local() for p in self.primitives])
        self._origins = np.array([p.origin for p in self.primitives])
        self._static_rows = np.array([p.link == "base_link" for p in self.primitives])
        self._pair_cache: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._last_env_bound = self._last_self_bound = 0.0
        self._held_local: np.ndarray = np.zeros((0, 4, 4))
        self._held_objects: list[fcl.CollisionObject] = []
        self._held_half = 0.0
        self.set_obstacles(layout_obstacles(layout))

    # --- scene contents -------------------------------------------------------------------------------
    def set_obstacles(self, obstacles: list[Obstacle]) -> None:
        """Replace every obstacle (include `layout_obstacles` to keep the table and fixture)."""
        self.obstacles = list(obstacles)
        self._obs_center = np.array([o.center for o in self.obstacles]).reshape(-1, 3)
        self._obs_half = np.array([o.aabb_half() for o in self.obstacles]).reshape(-1, 3)
        self._obs_objects = [
            fcl.CollisionObject(fcl.Box(*(2.0 * np.asarray(o.half))), fcl.Transform(o.rotation, np.asarray(o.center)))
            for o in self.obstacles
        ]
        self._obs_group = np.array([o.group for o in self.obstacles])

    def set_cell_contents(self, table_cubes: dict | None = None, assembly_cubes: list | None = None) -> None:
        """Table, fixture, the cubes of each piece on the table ({id: CubeSet, or centres if axis-aligned})
        and of the assembly (centres)."""
        s = self.layout.cube_size
        obstacles = layout_obstacles(self.layout)
        for piece_id, cubes in (table_cubes or {}).items():
            if isinstance(cubes, CubeSet):
                obstacles += cube_obstacles(cubes.centers, s, f"piece:{piece_id}", rotation=cubes.rotation)
            else:
                obstacles += cube_obstacles(cubes, s, f"piece:{piece_id}")
        obstacles += cube_obstacles(assembly_cubes or [], s, "assembly")
        self.set_obstacles(obstacles)

    def set_held(self, cube_centers_in_tcp: list | None) -> None:
        """Attach the piece in hand: its cube centres in the TCP frame (None or [] releases it)."""
        centers = [] if cube_centers_in_tcp is None else list(cube_centers_in_tcp)
        half = self.layout.cube_size / 2.0 - CUBE_CONTACT_SLACK
        self._held_half = half
        self._held_local = np.array([np.block([[np.eye(3), np.asarray(c, float).reshape(3, 1)], [np.zeros((1, 3)), 1.0]])
                                     for c in centers]).reshape(-1, 4, 4)
        self._held_objects = [fcl.CollisionObject(fcl.Box(2 * half, 2 * half, 2 * half), fcl.Transform())
                              for _ in centers]
        self._static_rows = np.array([p.link == "base_link" for p in self.primitives] + [False] * len(centers))

    # --- geometry at a configuration ------------------------------------------------------------------
    def part_poses(self, q, finger_half_opening: float) -> tuple[np.ndarray, np.ndarray]:
        """World poses of every robot primitive and of every held cube at q."""
        frames = np.array(self.kin.frame_poses(q, self._frames + ("tcp",), finger_half_opening))
        self._last_frames = frames
        prim = frames[self._frame_of] @ self._origins
        held = frames[-1] @ self._held_local if len(self._held_local) else np.zeros((0, 4, 4))
        return prim, held

    def _aabbs(self, prim: np.ndarray, held: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[str]]:
        rot = np.abs(prim[:, :3, :3])
        half = np.einsum("nij,nj->ni", rot, self._half_local)
        centers, halves = prim[:, :3, 3], half
        names = [p.link for p in self.primitives]
        if len(held):
            h = np.einsum("nij,j->ni", np.abs(held[:, :3, :3]), np.full(3, self._held_half))
            centers = np.vstack([centers, held[:, :3, 3]])
            halves = np.vstack([halves, h])
            names = names + ["held"] * len(held)
        return centers, halves, names

    @staticmethod
    def _gaps(ca, ha, cb, hb) -> np.ndarray:
        """Euclidean gap between every AABB of set a and of set b (0 where they overlap)."""
        d = np.abs(ca[:, None, :] - cb[None, :, :]) - ha[:, None, :] - hb[None, :, :]
        return np.sqrt(np.sum(np.maximum(d, 0.0) ** 2, axis=2))

    def _self_pair_indices(self, n_held: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if n_held not in self._pair_cache:
            names = [p.link for p in self.primitives] + ["held"] * n_held
            pairs = [(i, j) for a, b in _SELF_PAIRS for i, ni in enumerate(names) if ni == a
                     for j, nj in enumerate(names) if nj == b]
            arr = np.array(pairs, dtype=int).reshape(-1, 2)
            base = np.array([names[i] == "base_link" for i in arr[:, 0]], dtype=bool)
            self._pair_cache[n_held] = (arr[:, 0], arr[:, 1], base)
        return self._pair_cache[n_held]

    def inspect(self, q, finger_half_opening: float = 0.0, ignore_groups: tuple[str, ...] = ()):
        """Exact contacts at q and a lower bound (m) on the clearance to obstacles and between self pairs."""
        prim, held = self.part_poses(q, finger_half_opening)
        centers, halves, names = self._aabbs(prim, held)
        objects = self._robot_objects + self._held_objects
        poses = np.concatenate([prim, held]) if len(held) else prim
        gaps_env = self._gaps(centers, halves, self._obs_center, self._obs_half)
        gaps_env[self._static_rows] = np.inf
        if ignore_groups:
            ignored = np.array([any(g == p or g.startswith(p + ":") for p in ignore_groups) for g in self._obs_group])
            gaps_env[:, ignored] = np.inf
        pi, pj, self_base = self._self_pair_indices(len(held))
        d = np.abs(centers[pi] - centers[pj]) - halves[pi] - halves[pj]
        gaps_self = np.sqrt(np.sum(np.maximum(d, 0.0) ** 2, axis=1))
        # Both parts of a self pair move: each may travel only half the gap. Pairs with the base behave like
        # obstacles (J1 moves one side only); the others move rigidly together under J1.
        bound_env = min(float(gaps_env.min(initial=math.inf)), float(gaps_self[self_base].min(initial=math.inf)))
        self._last_self_bound = float(gaps_self[~self_base].min(initial=math.inf)) / 2.0
        bound = min(bound_env, self._last_self_bound)
        self._last_env_bound = bound_env
        contacts: dict[Contact, None] = {}
        placed: set[int] = set()
        request = fcl.CollisionRequest()

        def place(i: int) -> fcl.CollisionObject:
            if i not in placed:
                objects[i].setTransform(fcl.Transform(poses[i][:3, :3], poses[i][:3, 3]))
                placed.add(i)
            return objects[i]

        for i, j in zip(*np.nonzero(gaps_env <= 0.0), strict=True):
            if fcl.collide(place(int(i)), self._obs_objects[j], request, fcl.CollisionResult()):
                contacts[Contact(names[i], self.obstacles[j].name)] = None
        for k in np.nonzero(gaps_self <= 0.0)[0]:
            i, j = int(pi[k]), int(pj[k])
            if fcl.collide(place(i), place(j), request, fcl.CollisionResult()):
                contacts[Contact(names[i], names[j])] = None
        return list(contacts), bound, prim

    def in_collision(self, q, finger_half_opening: float = 0.0, ignore_groups: tuple[str, ...] = ()) -> bool:
        """Whether any robot part or the held piece touches an obstacle or a non-adjacent part at q."""
        return bool(self.inspect(q, finger_half_opening, ignore_groups)[0])

    def _sweep_radii(self) -> np.ndarray:
        """Per joint, the largest distance from its axis to any moving point beyond it (m), at the last
        configuration `part_poses` saw."""
        frames = self._last_frames
        joints = frames[self._joint_frame_rows]
        points = frames[self._joint_frame_rows[1:] + [len(frames) - 1], :3, 3]
        # Every moving primitive (and a held piece of up to 3 cubes) lies within SKELETON_REACH of the chain
        # of link origins ending at the TCP, and distance to an axis is convex along that chain, so the largest
        # point distance plus the reach bounds every part. Distance to the joint's origin bounds the distance
        # to its axis (cheaper, slightly conservative). link_1's own cylinder sits within 0.2 m of J1.
        distance = np.linalg.norm(points[None, :, :] - joints[:, None, :3, 3], axis=2)
        distance[self._upper_tri] = 0.0  # points before joint i do not move with it
        radii = distance.max(axis=1) + SKELETON_REACH
        radii[0] = max(radii[0], 0.2)
        return radii

    def check_joint_path(self, waypoints, finger_half_opening: float = 0.0, ignore_groups: tuple[str, ...] = (),
                         max_step: float = math.radians(1.0)) -> PathCheck:
        """Check a joint path (piecewise linear through the waypoints) for collisions.

        Sound and coarse to fine: from each checked configuration the path advances as far as the clearance
        bound certifies (no point of the arm can travel farther than the clearance), but at least `max_step`
        rad of joint motion (1 deg); so where the arm is close to something it is sampled at <= 1 deg and
        where it is far it jumps, and every waypoint's segment is covered.
        """
        qs = np.array([np.asarray(w, dtype=float) for w in waypoints])
        deltas = np.diff(qs, axis=0)
        spans = np.max(np.abs(deltas), axis=1) if len(qs) > 1 else np.zeros(0)
        checks = 0
        segment, s = 0, 0.0  # position on the polyline: segment index and fraction within it
        while True:
            q = qs[segment] + s * deltas[segment] if segment < len(deltas) else qs[-1]
            contacts, bound, _ = self.inspect(q, finger_half_opening, ignore_groups)
            checks += 1
            if contacts:
                return PathCheck(False, tuple(contacts), segment, checks)
            if segment >= len(deltas):
                return PathCheck(True, (), None, checks)
            env_budget, self_budget = 0.9 * self._last_env_bound, 0.9 * self._last_self_bound
            radii = self._sweep_radii() + max(bound, 0.0)
            joint_budget = max_step  # the minimum advance, in rad of the fastest joint
            while segment < len(deltas):
                delta, span = deltas[segment], spans[segment]
                if span == 0.0:
                    segment, s = segment + 1, 0.0
                    continue
                travel = np.abs(delta) * radii
                per_env, per_self = float(travel.sum()), float(travel[1:].sum())
                room = 1.0 - s
                by_bound = min(env_budget / per_env if per_env > 0 else math.inf,
                               self_budget / per_self if per_self > 0 else math.inf)
                by_step = joint_budget / span
                advance = min(room, max(by_bound, by_step))
                if advance < room:
                    s += advance
                    break
                env_budget -= room * per_env
                self_budget -= room * per_self
                joint_budget -= room * span
                segment, s = segment + 1, 0.0
                if env_budget <= 0 and self_budget <= 0 and joint_budget <= 0:
                    break
