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
from world_model.robot.kinematics import URDF_PATH, M0609Kinematics, urdf_origin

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
            origin = urdf_origin(collision.find("origin"))
            if box is not None:
                size = tuple(float(v) for v in box.get("size").split())
                found.append(Primitive(link.get("name"), "box", size, origin))
            elif cylinder is not None:
                size = (float(cylinder.get("radius")), float(cylinder.get("length")))
                found.append(Primitive(link.get("name"), "cylinder", size, origin))
    return tuple(found)


@dataclass(frozen=True, slots=True)
class Obstacle:
    """A box in the cell: name, group ('table', 'fixture', 'stand', 'assembly', 'piece:<id>'), centre, half extents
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
    """The table top (z <= table_height), the L-shaped fixture at the assembly corner and the regrasp stand."""
    tx, ty = layout.table_size
    top = layout.table_height
    s, t, h = layout.cube_size, layout.fixture_thickness, layout.fixture_height
    ox, oy, oz = layout.assembly_origin
    stand = layout.regrasp_stand
    return [
        Obstacle("table", "table", (0.0, 0.0, top - 0.025), (tx / 2, ty / 2, 0.025)),
        Obstacle("fixture_x", "fixture", (ox - t / 2, oy + (3 * s - t) / 2, top + h / 2), (t / 2, (3 * s + t) / 2, h / 2)),
        Obstacle("fixture_y", "fixture", (ox + 3 * s / 2, oy - t / 2, top + h / 2), (3 * s / 2, t / 2, h / 2)),
        Obstacle("regrasp_stand", "stand", (stand.center[0], stand.center[1], top + stand.height / 2),
                 (stand.size[0] / 2, stand.size[1] / 2, stand.height / 2)),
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
        self._fcl_cache: dict[tuple, fcl.CollisionObject] = {}
        self._targets_key: tuple | None = None
        self._targets: tuple = ()
        self._held_cache: dict[int, list[fcl.CollisionObject]] = {}
        self.set_held(None)
        self.set_obstacles(layout_obstacles(layout))

    # --- scene contents -------------------------------------------------------------------------------
    def set_obstacles(self, obstacles: list[Obstacle]) -> None:
        """Replace every obstacle (include `layout_obstacles` to keep the table and fixture)."""
        self.obstacles = list(obstacles)
        self._obs_center = np.array([o.center for o in self.obstacles]).reshape(-1, 3)
        self._obs_half = np.array([o.aabb_half() for o in self.obstacles]).reshape(-1, 3)
        self._obs_objects = [self._obstacle_object(o) for o in self.obstacles]
        self._obs_group = np.array([o.group for o in self.obstacles])

    def _obstacle_object(self, o: Obstacle) -> fcl.CollisionObject:
        """The fcl box of an obstacle, built once per distinct box (the table, fixture and placed cubes recur
        in every scene a plan sets up)."""
        key = (o.center, o.half, o.rotation.tobytes())
        found = self._fcl_cache.get(key)
        if found is None:
            if len(self._fcl_cache) > FCL_CACHE_SIZE:
                self._fcl_cache.clear()
            found = fcl.CollisionObject(fcl.Box(*(2.0 * np.asarray(o.half))), fcl.Transform(o.rotation, np.asarray(o.center)))
            self._fcl_cache[key] = found
        return found

    def set_cell_contents(self, table_cubes: dict | None = None, assembly_cubes: list | None = None,
                          piece_margin: float = 0.0, fixed_cubes: dict | None = None) -> None:
        """Table, fixture, the cubes of each piece on the table ({id: CubeSet, or centres if axis-aligned}),
        grown by `piece_margin` (m) a side, more cubes in the same form not grown, and the assembly (centres)."""
        s = self.layout.cube_size
        obstacles = layout_obstacles(self.layout)
        cube_sets = [(cubes, piece_id, CUBE_CONTACT_SLACK - piece_margin) for piece_id, cubes in (table_cubes or {}).items()]
        cube_sets += [(cubes, piece_id, CUBE_CONTACT_SLACK) for piece_id, cubes in (fixed_cubes or {}).items()]
        for cubes, piece_id, slack in cube_sets:
            if isinstance(cubes, CubeSet):
                obstacles += cube_obstacles(cubes.centers, s, f"piece:{piece_id}", slack, cubes.rotation)
            else:
                obstacles += cube_obstacles(cubes, s, f"piece:{piece_id}", slack)
        obstacles += cube_obstacles(assembly_cubes or [], s, "assembly")
        self.set_obstacles(obstacles)

    def set_held(self, cube_centers_in_tcp: list | None) -> None:
        """Attach the piece in hand: its cube centres in the TCP frame (None or [] releases it)."""
        centers = [] if cube_centers_in_tcp is None else list(cube_centers_in_tcp)
        half = self.layout.cube_size / 2.0 - CUBE_CONTACT_SLACK
        self._held_half = half
        self._held_local = np.array([np.block([[np.eye(3), np.asarray(c, float).reshape(3, 1)], [np.zeros((1, 3)), 1.0]])
                                     for c in centers]).reshape(-1, 4, 4)
        if len(centers) not in self._held_cache:  # their poses are set at every check
            self._held_cache[len(centers)] = [fcl.CollisionObject(fcl.Box(2 * half, 2 * half, 2 * half), fcl.Transform())
                                              for _ in centers]
        self._held_objects = self._held_cache[len(centers)]
        self._static_rows = np.array([p.link == "base_link" for p in self.primitives] + [False] * len(centers))
        self._part_half_local = np.vstack([self._half_local, np.full((len(centers), 3), half)])
        self._part_names = [p.link for p in self.primitives] + ["held"] * len(centers)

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

    def sweep_radii(self, frames: np.ndarray) -> np.ndarray:
        """(N, 6): per configuration and joint, a bound on the distance from the joint's origin (hence its
        axis) to any moving point beyond it (m); `frames` are the (N, F, 4, 4) poses of `self._frames` + TCP."""
        joints = frames[:, self._joint_frame_rows][:, :, :3, 3]
        points = frames[:, self._joint_frame_rows[1:] + [frames.shape[1] - 1]][:, :, :3, 3]
        # Every moving primitive (and a held piece of up to 3 cubes) lies within SKELETON_REACH of the chain
        # of link origins ending at the TCP, and distance to a point is convex along that chain, so the
        # largest origin distance plus the reach bounds every part. link_1's own cylinder sits within 0.2 m.
        distance = np.linalg.norm(points[:, None, :, :] - joints[:, :, None, :], axis=3)
        distance[:, self._upper_tri] = 0.0  # points before joint i do not move with it
        radii = distance.max(axis=2) + SKELETON_REACH
        radii[:, 0] = np.maximum(radii[:, 0], 0.2)
        return radii

    def _evaluate(self, qs: np.ndarray, finger_half_opening: float, ignore_groups: tuple[str, ...],
                  stop_at_first: bool = True) -> _Samples:
        """Exact contacts (fcl, on the pairs whose AABBs overlap) and clearance lower bounds at many
        configurations in one batch; contacts are searched in row order and stop at the first colliding row."""
        # One product gives every primitive, the held cubes, the link origins (for the reach radii) and the TCP.
        n_prim, n_held = len(self.primitives), len(self._held_local)
        everything = self.kin.chain.poses_by_plan(qs, self._fk_plan(finger_half_opening))
        poses = everything[:, :n_prim + n_held]
        frames = everything[:, n_prim + n_held:]  # link_1 ... link_6, TCP: what sweep_radii reads
        centers = poses[:, :, :3, 3]
        halves = (np.abs(poses[:, :, :3, :3]) @ self._part_half_local[:, :, None])[..., 0]
        # Obstacle pairs: keep those a part's AABB over the whole batch comes within PAIR_MARGIN of; any
        # other pair is farther than its batch-wide gap at every row, which then bounds the clearance.
        moving = np.nonzero(~self._static_rows)[0]
        active = np.nonzero(self._active_obstacles(ignore_groups))[0]
        env_floor = math.inf
        pr = po = np.zeros(0, dtype=int)
        lo_all, hi_all = (centers - halves).min(axis=0), (centers + halves).max(axis=0)
        if len(active):
            lo, hi = lo_all[moving], hi_all[moving]
            oc, oh = self._obs_center[active], self._obs_half[active]
            d = np.maximum(np.maximum(lo[:, None] - (oc + oh)[None], (oc - oh)[None] - hi[:, None]), 0.0)
            wide = np.sqrt(np.sum(d * d, axis=2))
            near = wide <= PAIR_MARGIN
            if np.any(~near):
                env_floor = float(wide[~near].min())
            kr, ko = np.nonzero(near)
            pr, po = moving[kr], active[ko]
        d = np.abs(centers[:, pr] - self._obs_center[po]) - halves[:, pr] - self._obs_half[po]
        env_gaps = np.sqrt(np.sum(np.maximum(d, 0.0) ** 2, axis=2))
        pi, pj, self_base = self._self_pair_indices(len(self._held_local))
        # Self pairs likewise: two parts whose AABBs over the whole batch stay PAIR_MARGIN apart are at least
        # that far apart at every row.
        d = np.maximum(np.maximum(lo_all[pi] - hi_all[pj], lo_all[pj] - hi_all[pi]), 0.0)
        wide = np.sqrt(np.sum(d * d, axis=1))
        near = wide <= PAIR_MARGIN
        far_base, far_moving = wide[~near & self_base], wide[~near & ~self_base]
        pi, pj, self_base = pi[near], pj[near], self_base[near]
        d = np.abs(centers[:, pi] - centers[:, pj]) - halves[:, pi] - halves[:, pj]
        self_gaps = np.sqrt(np.sum(np.maximum(d, 0.0) ** 2, axis=2))
        env_floor = min(env_floor, float(far_base.min(initial=math.inf)))
        g_env = np.minimum(env_gaps.min(axis=1, initial=env_floor), self_gaps[:, self_base].min(axis=1, initial=math.inf))
        g_self = self_gaps[:, ~self_base].min(axis=1, initial=float(far_moving.min(initial=math.inf)))
        # Exact checks, row by row in path order, only where AABBs overlap.
        env_hits, self_hits = env_gaps <= 0.0, self_gaps <= 0.0
        rows = np.nonzero(env_hits.any(axis=1) | self_hits.any(axis=1))[0]
        objects = self._robot_objects + self._held_objects
        names = self._part_names
        request = fcl.CollisionRequest()
        first, found = None, ()
        exact = 0
        for row in rows:
            placed: set[int] = set()

            def place(i: int, row: int = row, placed: set[int] = placed) -> fcl.CollisionObject:
                if i not in placed:
                    objects[i].setTransform(fcl.Transform(poses[row, i, :3, :3], poses[row, i, :3, 3]))
                    placed.add(i)
                return objects[i]

            contacts: dict[Contact, None] = {}
            for k in np.nonzero(env_hits[row])[0]:
                i, j = int(pr[k]), int(po[k])
                exact += 1
                if fcl.collide(place(i), self._obs_objects[j], request, fcl.CollisionResult()):
                    contacts[Contact(names[i], self.obstacles[j].name)] = None
            for k in np.nonzero(self_hits[row])[0]:
                i, j = int(pi[k]), int(pj[k])
                exact += 1
                if fcl.collide(place(i), place(j), request, fcl.CollisionResult()):
                    contacts[Contact(names[i], names[j])] = None
            if contacts:
                first, found = int(row), tuple(contacts)
                if stop_at_first:
                    break
        return _Samples(first, found, g_env, g_self, self._radii(frames), frames[:, -1, :3, 3], exact)

    def _fk_plan(self, finger_half_opening: float) -> tuple:
        """The batched-FK plan for every primitive, held cube, link_1 ... link_6 origin and the TCP, cached per
        opening and held piece."""
        key = (finger_half_opening, self._held_local.tobytes())
        if self._targets_key != key:
            targets = tuple([(p.link, p.origin) for p in self.primitives]
                            + [("tcp", m) for m in self._held_local]
                            + [(f"link_{i}", np.eye(4)) for i in range(1, 7)] + [("tcp", np.eye(4))])
            self._targets = self.kin.chain.target_plan(targets, finger_half_opening)
            self._targets_key = key
        return self._targets

    def _radii(self, frames: np.ndarray) -> np.ndarray:
        """sweep_radii from the (N, 7, 4, 4) poses of link_1 ... link_6 and the TCP."""
        joints = frames[:, :6, :3, 3]
        points = frames[:, 1:, :3, 3]
        distance = np.linalg.norm(points[:, None, :, :] - joints[:, :, None, :], axis=3)
        distance[:, self._upper_tri] = 0.0
        radii = distance.max(axis=2) + SKELETON_REACH
        radii[:, 0] = np.maximum(radii[:, 0], 0.2)
        return radii

    def _active_obstacles(self, ignore_groups: tuple[str, ...]) -> np.ndarray:
        if not ignore_groups:
            return np.ones(len(self.obstacles), dtype=bool)
        return np.array([not any(g == p or g.startswith(p + ":") for p in ignore_groups) for g in self._obs_group],
                        dtype=bool).reshape(-1)

    def first_contact(self, qs, finger_half_opening: float = 0.0,
                      ignore_groups: tuple[str, ...] = ()) -> tuple[int, tuple[Contact, ...]] | None:
        """Exact check of every configuration (rows of qs), no interval reasoning: the first colliding row and
        its contacts, or None. For validators that sample densely themselves."""
        qs = np.atleast_2d(np.asarray(qs, dtype=float))
        result = self._evaluate(qs, finger_half_opening, ignore_groups)
        return None if result.first is None else (result.first, result.contacts)

    def check_joint_path(self, waypoints, finger_half_opening: float = 0.0, ignore_groups: tuple[str, ...] = (),
                         max_step: float = math.radians(1.0), linear_step: float = 0.005) -> PathCheck:
        """Check a joint path (piecewise linear through the waypoints) for collisions.

        Coarse to fine, in batches, and complete to the sampling resolution (a grazing contact narrower than
        `max_step` / `linear_step` can pass between two samples): configurations at most `max_step` apart are
        checked exactly; between two of them the interval is certified free when the clearance bounds at its
        ends exceed the farthest any point of the arm can travel (sum over joints of joint motion x reach);
        where they do not (the arm is close to something), it is refined until neighbouring checked
        configurations are <= `max_step` (1 deg) and <= `linear_step` (5 mm of TCP travel) apart.
        """
        qs = np.array([np.asarray(w, dtype=float) for w in waypoints]).reshape(-1, 6)
        # A first pass at about the resolution: one batch, and a second only where the bounds do not certify
        # and the first was coarser than the resolution (a coarser first pass costs more batches than rows saved).
        dense, segment_of = _densify(qs, max_step)
        variation = np.vstack([np.zeros((1, 6)), np.cumsum(np.abs(np.diff(dense, axis=0)), axis=0)])
        u = _stride(variation, max_step)
        samples = self._evaluate(_at(dense, u), finger_half_opening, ignore_groups)
        checks = len(u)
        for _ in range(MAX_REFINEMENTS):
            if samples.first is not None:
                return PathCheck(False, samples.contacts, int(segment_of[int(u[samples.first])]), checks)
            bad = self._uncertified(u, samples, variation, max_step, linear_step)
            if not np.any(bad):
                return PathCheck(True, (), None, checks)
            new_u = np.concatenate([_inside(u[k], u[k + 1], samples.tcp[k], samples.tcp[k + 1],
                                            variation, max_step, linear_step) for k in np.nonzero(bad)[0]])
            extra = self._evaluate(_at(dense, new_u), finger_half_opening, ignore_groups)
            checks += len(new_u)
            u, samples = _merge(u, samples, new_u, extra)
        # Not resolved within the refinement budget (never seen): unproven counts as not free.
        if samples.first is not None:
            return PathCheck(False, samples.contacts, int(segment_of[int(u[samples.first])]), checks)
        left = np.nonzero(self._uncertified(u, samples, variation, max_step, linear_step))[0]
        if not len(left):
            return PathCheck(True, (), None, checks)
        k = int(left[0])
        return PathCheck(False, (Contact("path", "not certified at the sampling resolution"),),
                         int(segment_of[int(u[k])]), checks)

    @staticmethod
    def _uncertified(u: np.ndarray, s: _Samples, variation: np.ndarray, max_step: float,
                     linear_step: float) -> np.ndarray:
        """Intervals between neighbouring samples that the clearance bounds do not certify and that are
        coarser than the sampling resolution."""
        if len(u) < 2:
            return np.zeros(0, dtype=bool)
        v = _variation_at(variation, u[1:]) - _variation_at(variation, u[:-1])
        total = v.sum(axis=1)
        radii = np.minimum(s.radii[:-1], s.radii[1:])
        # A point's distance to a joint axis grows by at most its own travel T within the interval, so
        # T <= sum_j v_j (r_j + T), i.e. T <= sum_j v_j r_j / (1 - sum_j v_j).
        scale = 1.0 / np.maximum(1.0 - total, 1e-9)
        travel_env = np.sum(v * radii, axis=1) * scale
        travel_self = np.sum(v[:, 1:] * radii[:, 1:], axis=1) * scale  # J1 turns both parts of a pair alike
        certified = (CLEARANCE_SAFETY * (s.g_env[:-1] + s.g_env[1:]) > travel_env) & \
                    (CLEARANCE_SAFETY * (s.g_self[:-1] + s.g_self[1:]) > 2.0 * travel_self)
        chord = np.linalg.norm(s.tcp[1:] - s.tcp[:-1], axis=1)
        fine = (v.max(axis=1) <= max_step * (1 + 1e-9)) & (chord <= linear_step)
        tiny = v.max(axis=1) <= max_step / 64  # finer than any sampling this check promises: accept
        return total.astype(bool) & ~certified & ~fine & ~tiny


@dataclass(frozen=True, slots=True)
class _Samples:
    """Per-configuration results of one batch: the first colliding row and its contacts, clearance bounds to
    obstacles (and base pairs) and between moving self pairs, joint reach radii and TCP positions."""

    first: int | None
    contacts: tuple[Contact, ...]
    g_env: np.ndarray
    g_self: np.ndarray
    radii: np.ndarray
    tcp: np.ndarray
    exact: int


FCL_CACHE_SIZE = 4096  # distinct obstacle boxes kept as fcl objects
# Obstacle pairs farther apart than this over a whole batch skip the per-configuration bound computation.
PAIR_MARGIN = 0.05
# The clearance bounds certify an interval only with 10 % to spare (rounding of the FK and of fcl).
CLEARANCE_SAFETY = 0.9
MAX_REFINEMENTS = 20  # each round at least halves every unresolved interval
STRIDE_FRACTION = 0.5  # first-pass spacing in max_step units (tuned: fewer rows vs a second batch)


def _densify(qs: np.ndarray, max_step: float) -> tuple[np.ndarray, np.ndarray]:
    """The polyline through the waypoints with steps of at most max_step in every joint, and the index of the
    waypoint segment each point lies on."""
    if len(qs) == 1:
        return qs, np.zeros(1, dtype=int)
    deltas = np.diff(qs, axis=0)
    pieces = np.maximum(1, np.ceil(np.max(np.abs(deltas), axis=1) / max_step - 1e-9).astype(int))
    if np.all(pieces == 1):  # already dense (a sampled trajectory)
        return qs, np.concatenate([[0], np.arange(len(deltas))])
    segment = np.repeat(np.arange(len(deltas)), pieces)
    ends = np.cumsum(pieces)
    fraction = (np.arange(len(segment)) - (ends - pieces)[segment] + 1) / pieces[segment]
    dense = qs[segment] + fraction[:, None] * deltas[segment]
    return np.vstack([qs[:1], dense]), np.concatenate([[0], segment])


def _stride(variation: np.ndarray, max_step: float) -> np.ndarray:
    """Dense points to check first (both ends included): the last of each run of points within half a step of
    cumulative motion, so neighbours are about max_step apart. Only a first guess: `_uncertified` refines
    whatever is coarser than the resolution."""
    c = _motion_measure(variation)
    group = np.floor(c / (max_step * STRIDE_FRACTION))
    last = np.nonzero(np.diff(group) != 0)[0]
    chosen = np.unique(np.concatenate([[0], last, [len(variation) - 1]]))
    return chosen.astype(float)


def _motion_measure(variation: np.ndarray) -> np.ndarray:
    """Cumulative largest joint step along the polyline: non-decreasing, and between any two points at least
    the motion of every joint."""
    if len(variation) < 2:
        return np.zeros(len(variation))
    return np.concatenate([[0.0], np.cumsum(np.max(np.diff(variation, axis=0), axis=1))])


def _variation_at(variation: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Cumulative per-joint motion at fractional polyline positions u."""
    k = np.minimum(np.floor(u).astype(int), len(variation) - 2) if len(variation) > 1 else np.zeros(len(u), int)
    f = (u - k)[:, None]
    upper = variation[np.minimum(k + 1, len(variation) - 1)]
    return variation[k] * (1 - f) + upper * f


def _at(dense: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Configurations at fractional polyline positions u (linear between dense points)."""
    if len(dense) == 1:
        return np.repeat(dense, len(u), axis=0)
    k = np.minimum(np.floor(u).astype(int), len(dense) - 2)
    f = (u - k)[:, None]
    return dense[k] * (1 - f) + dense[k + 1] * f


def _inside(ua: float, ub: float, tcp_a: np.ndarray, tcp_b: np.ndarray, variation: np.ndarray, max_step: float,
            linear_step: float) -> np.ndarray:
    """New sample positions strictly inside (ua, ub), evenly spaced in joint motion and as many as the joint
    and TCP resolutions need (from the interval's joint motion and its ends' TCP distance)."""
    va, vb = _variation_at(variation, np.array([ua, ub]))
    v = float(np.max(vb - va))
    chord = float(np.linalg.norm(tcp_b - tcp_a))
    n = max(2, int(math.ceil(max(v / max_step, chord / linear_step) - 1e-9)))
    lo, hi = int(math.floor(ua)), min(int(math.ceil(ub)), len(variation) - 1)
    knots = np.arange(lo, hi + 1, dtype=float)
    measure = _motion_measure(variation[lo:hi + 1])
    ma, mb = np.interp([ua, ub], knots, measure)
    u = np.interp(ma + (mb - ma) * np.arange(1, n) / n, measure, knots)
    u = u[(u > ua) & (u < ub)]
    return np.unique(u) if len(u) else ua + (ub - ua) * np.arange(1, n) / n


def _merge(u: np.ndarray, a: _Samples, new_u: np.ndarray, b: _Samples) -> tuple[np.ndarray, _Samples]:
    """Both sample sets in path order (the first contact, if any, is the earliest along the path)."""
    all_u = np.concatenate([u, new_u])
    order = np.argsort(all_u, kind="stable")
    firsts = [x for x in ((a.first, a.contacts, u), (b.first, b.contacts, new_u)) if x[0] is not None]
    first, contacts = None, ()
    if firsts:
        at, contacts, where = min(firsts, key=lambda x: x[2][x[0]])
        first = int(np.nonzero(all_u[order] == where[at])[0][0])

    def cat(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return np.concatenate([x, y])[order]

    return all_u[order], _Samples(first, contacts, cat(a.g_env, b.g_env), cat(a.g_self, b.g_self),
                                  cat(a.radii, b.radii), cat(a.tcp, b.tcp), a.exact + b.exact)
