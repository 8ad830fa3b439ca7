"""Test-only MuJoCo renderer of Soma pieces on a table, seen by a pinhole RGB-D camera (D435i intrinsics).

Used by the perception tests (and by the benchmark when the simulator backend is not available) so that the
algorithms run on real rendered frames with depth noise. Ground truth lives here, never in perception code.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from skills.perception.piece_models import piece_model
from skills.perception.rigid import make_transform, rotation_z
from skills.perception.views import DepthView
from world_model.cell_layout import DEFAULT_LAYOUT
from world_model.puzzle.pieces import PIECE_LETTERS
from world_model.robot.tooling import D435I, CameraIntrinsics

PALETTE = {
    "V": (0.85, 0.2, 0.2), "L": (0.2, 0.7, 0.25), "T": (0.2, 0.35, 0.85), "Z": (0.9, 0.8, 0.15),
    "A": (0.8, 0.3, 0.8), "B": (0.2, 0.8, 0.8), "P": (0.95, 0.55, 0.15),
}


@dataclass
class PlacedPiece:
    """A piece in the scene: letter, true pose (model -> base) and colour."""

    letter: str
    pose: np.ndarray
    color: tuple[float, float, float] = (0.5, 0.5, 0.5)


@dataclass
class Scene:
    """Pieces on the table (z = 0) plus optional extra boxes (centre, half sizes, colour)."""

    pieces: list[PlacedPiece]
    boxes: list[tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]] = field(
        default_factory=list
    )
    cube_size: float = DEFAULT_LAYOUT.cube_size


def look_at(eye, target, right_hint=(0.0, -1.0, 0.0)) -> np.ndarray:
    """Optical-frame pose (x right, y down, z forward) at `eye` looking at `target`."""
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.asarray(right_hint, float) - np.dot(right_hint, z) * z
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return make_transform(np.column_stack([x, y, z]), eye)


def _quat(rotation: np.ndarray) -> str:
    x, y, z, w = Rotation.from_matrix(rotation).as_quat()
    return f"{w} {x} {y} {z}"


def _xml(scene: Scene, intrinsics: CameraIntrinsics) -> str:
    fovy = np.degrees(2 * np.arctan(intrinsics.height / 2 / intrinsics.fy))
    bodies = []
    half = scene.cube_size / 2
    for index, piece in enumerate(scene.pieces):
        model = piece_model(piece.letter, scene.cube_size)
        geoms = "".join(
            f'<geom type="box" size="{half} {half} {half}" pos="{c[0]} {c[1]} {c[2]}" rgba="{piece.color[0]} '
            f'{piece.color[1]} {piece.color[2]} 1"/>'
            for c in model.cell_centers()
        )
        p = piece.pose[:3, 3]
        bodies.append(f'<body name="piece{index}" pos="{p[0]} {p[1]} {p[2]}" quat="{_quat(piece.pose[:3, :3])}">{geoms}</body>')
    for centre, size, color in scene.boxes:
        bodies.append(
            f'<geom type="box" pos="{centre[0]} {centre[1]} {centre[2]}" size="{size[0]} {size[1]} {size[2]}" '
            f'rgba="{color[0]} {color[1]} {color[2]} 1"/>'
        )
    return f"""<mujoco>
  <visual><global offwidth="{intrinsics.width}" offheight="{intrinsics.height}" fovy="{fovy}"/>
    <quality shadowsize="0" offsamples="0"/><map znear="0.01" zfar="5"/></visual>
  <worldbody>
    <light pos="0.3 0.3 2" dir="0 0 -1" directional="true" castshadow="false"/>
    <geom type="box" pos="0.2 0 -0.01" size="0.8 0.8 0.01" rgba="0.55 0.5 0.45 1"/>
    {''.join(bodies)}
    <camera name="wrist" pos="0 0 1" fovy="{fovy}"/>
  </worldbody>
</mujoco>"""


class SceneRenderer:
    """Renders depth + colour of a Scene from any camera pose, with Gaussian depth noise."""

    def __init__(self, scene: Scene, intrinsics: CameraIntrinsics | None = None) -> None:
        # MuJoCo's frustum is centred on the image, i.e. at (W-1)/2, (H-1)/2 in pixel-centre coordinates.
        base = intrinsics or D435I.intrinsics
        self.intrinsics = CameraIntrinsics(
            base.width, base.height, base.fy, base.fy, (base.width - 1) / 2, (base.height - 1) / 2
        )
        self.model = mujoco.MjModel.from_xml_string(_xml(scene, self.intrinsics))
        self.data = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, self.data)
        self.renderer = mujoco.Renderer(self.model, self.intrinsics.height, self.intrinsics.width)
        self.camera_id = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, "wrist")

    def close(self) -> None:
        """Free the OpenGL context."""
        self.renderer.close()

    def _set_camera(self, camera_to_base: np.ndarray) -> None:
        # MuJoCo cameras look along -z with y up: flip the optical y and z axes.
        rotation = camera_to_base[:3, :3] @ np.diag([1.0, -1.0, -1.0])
        self.model.cam_pos[self.camera_id] = camera_to_base[:3, 3]
        self.model.cam_quat[self.camera_id] = np.roll(Rotation.from_matrix(rotation).as_quat(), 1)
        mujoco.mj_forward(self.model, self.data)

    def render(self, camera_to_base: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Noise-free (depth m, rgb uint8) from an optical-frame pose."""
        self._set_camera(camera_to_base)
        self.renderer.update_scene(self.data, camera=self.camera_id)
        rgb = self.renderer.render().copy()
        self.renderer.enable_depth_rendering()
        self.renderer.update_scene(self.data, camera=self.camera_id)
        depth = self.renderer.render().astype(np.float32).copy()
        self.renderer.disable_depth_rendering()
        return depth, rgb

    def burst(
        self, camera_to_base: np.ndarray, rng: np.random.Generator, frames: int = 5, sigma: float = 0.002
    ) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """A burst of noisy frames of one camera pose (depth noise sigma in metres)."""
        depth, rgb = self.render(camera_to_base)
        depths = [(depth + rng.normal(0, sigma, depth.shape)).astype(np.float32) for _ in range(frames)]
        rgbs = [np.clip(rgb + rng.normal(0, 3, rgb.shape), 0, 255).astype(np.uint8) for _ in range(frames)]
        return depths, rgbs

    def view(self, camera_to_base: np.ndarray, rng: np.random.Generator, sigma: float = 0.002) -> DepthView:
        """One filtered view (5-frame burst, temporal + spatial filter) from an optical-frame pose."""
        from skills.perception.depth_filter import clean_burst

        depth, rgb = clean_burst(*self.burst(camera_to_base, rng, sigma=sigma))
        return DepthView(depth, rgb, self.intrinsics, camera_to_base)


def resting_pose(letter: str, orientation: int, yaw: float, xy, cube_size: float = DEFAULT_LAYOUT.cube_size) -> np.ndarray:
    """Pose of a piece lying on the table in a given orientation, yawed about its footprint corner."""
    footprint = piece_model(letter, cube_size).footprints[orientation]
    lattice = make_transform(rotation_z(yaw), [xy[0], xy[1], 0.0])
    return lattice @ footprint.model_in_lattice


def random_layout(
    rng: np.random.Generator, letters=PIECE_LETTERS, area=DEFAULT_LAYOUT.staging, gap: float = 0.012,
    cube_size: float = DEFAULT_LAYOUT.cube_size,
) -> list[PlacedPiece]:
    """The given pieces in random resting orientations and yaws, `gap` apart from each other, inside `area`."""
    for _ in range(50):
        placed: list[PlacedPiece] = []
        footprints: list[np.ndarray] = []
        for letter in letters:
            model = piece_model(letter, cube_size)
            outline = model.surface[::7]
            for _ in range(300):
                orientation = int(rng.integers(len(model.footprints)))
                pose = resting_pose(letter, orientation, float(rng.uniform(-np.pi, np.pi)), (0.0, 0.0), cube_size)
                xy = (outline @ pose[:3, :3].T + pose[:3, 3])[:, :2]
                low, high = xy.min(axis=0), xy.max(axis=0)
                lo = np.asarray(area.center) - np.asarray(area.size) / 2 - low
                hi = np.asarray(area.center) + np.asarray(area.size) / 2 - high
                if np.any(hi < lo):
                    continue
                shift = rng.uniform(lo, hi)
                xy = xy + shift
                if all(cKDTree(other).query(xy, distance_upper_bound=gap)[0].min() > gap for other in footprints):
                    pose[:2, 3] += shift
                    placed.append(PlacedPiece(letter, pose, PALETTE[letter]))
                    footprints.append(xy)
                    break
            else:
                break
        else:
            return placed
    raise RuntimeError(f"could not lay out {len(letters)} pieces apart in the area")


def figure_frame(layout=DEFAULT_LAYOUT) -> np.ndarray:
    """The assembly figure's frame: origin at cell (0, 0, 0)'s corner, axes along the base axes."""
    ox, oy, oz = layout.assembly_origin
    return make_transform(np.eye(3), [ox, oy, oz + layout.table_height])


def placed_pose(letter: str, orientation: int, anchor, layout=DEFAULT_LAYOUT) -> np.ndarray:
    """Pose of a piece placed in the figure in an orientation with its footprint corner at integer `anchor`."""
    footprint = piece_model(letter, layout.cube_size).footprints[orientation]
    shift = make_transform(np.eye(3), np.asarray(anchor, float) * layout.cube_size)
    return figure_frame(layout) @ shift @ footprint.model_in_lattice


def placed_cells(letter: str, orientation: int, anchor) -> set[tuple[int, int, int]]:
    """The figure cells a placed piece occupies."""
    from world_model.puzzle.rotations import orientations

    cells = orientations(piece_model(letter).cells)[orientation]
    return {(c[0] + anchor[0], c[1] + anchor[1], c[2] + anchor[2]) for c in cells}


def random_partial_assembly(
    rng: np.random.Generator, count: int, size=(3, 3, 3)
) -> list[tuple[str, int, tuple[int, int, int]]]:
    """Up to `count` pieces placed into the figure box without overlap, each cell resting on the floor or on a
    filled cell (what lowering pieces straight down can build): (letter, orientation, anchor) triples."""
    filled: set[tuple[int, int, int]] = set()
    placements = []
    letters = list(PIECE_LETTERS)
    rng.shuffle(letters)
    for letter in letters:
        if len(placements) >= count:
            break
        model = piece_model(letter)
        options = []
        for orientation in range(len(model.footprints)):
            for ax in range(size[0]):
                for ay in range(size[1]):
                    for az in range(size[2]):
                        cells = placed_cells(letter, orientation, (ax, ay, az))
                        if any(not all(0 <= c[i] < size[i] for i in range(3)) for c in cells) or cells & filled:
                            continue
                        union = filled | cells
                        if all(c[2] == 0 or (c[0], c[1], c[2] - 1) in union for c in cells) and all(
                            (c[0], c[1], z) in union for c in cells for z in range(c[2])
                        ):
                            options.append((orientation, (ax, ay, az), cells))
        if options:
            orientation, anchor, cells = options[int(rng.integers(len(options)))]
            placements.append((letter, orientation, anchor))
            filled |= cells
    return placements


def verify_views(pieces: list[PlacedPiece], seed: int) -> list[DepthView]:
    """Verify's two views of an assembly scene (skills.nodes.perceive.Verify): from above, and tilted 35 deg from
    the robot's side, aimed a cube above the table at the figure's centre column."""
    from skills.nodes.perceive import VERIFY_AZIMUTHS
    from skills.perception.viewpoints import inspection_poses

    s = DEFAULT_LAYOUT.cube_size
    centre = np.array([*DEFAULT_LAYOUT.cell_center((1, 1, 1))[:2], DEFAULT_LAYOUT.table_height + s])
    rng = np.random.default_rng(seed)
    renderer = SceneRenderer(Scene(pieces))
    try:
        return [renderer.view(pose, rng) for pose in inspection_poses(centre, 2, 0.45, 35.0, VERIFY_AZIMUTHS)]
    finally:
        renderer.close()
