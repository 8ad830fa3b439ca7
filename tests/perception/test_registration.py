"""Model registration with kiss-icp: recovers perturbed poses, reports a sensible covariance."""

import numpy as np

from skills.perception.piece_models import piece_model
from skills.perception.registration import register_to_model
from skills.perception.rigid import apply, from_rotvec, make_transform


def visible_cloud(letter, pose, rng, count=600, noise=0.001):
    model = piece_model(letter)
    normals = model.normals @ pose[:3, :3].T
    surface = apply(pose, model.surface)
    visible = np.zeros(len(surface), dtype=bool)
    for offset in ([0.15, 0.1, 0.4], [-0.1, -0.15, 0.4]):  # two oblique views from opposite sides
        camera = pose[:3, 3] + offset
        visible |= np.einsum("ij,ij->i", normals, camera - surface) > 0.05
    visible = surface[visible]
    points = visible[rng.choice(len(visible), count)]
    return points + rng.normal(0, noise, points.shape)


def test_recovers_perturbed_poses_of_every_piece():
    errors = []
    for seed, letter in enumerate("VLTZABP" * 4):
        rng = np.random.default_rng(seed)
        true = make_transform(from_rotvec([0.0, 0.0, rng.uniform(-np.pi, np.pi)]), [0.3, 0.3, 0.02])
        # About the error of the lattice-based initial guess: 1.5 mm and 1.2 deg.
        initial = true @ make_transform(from_rotvec(rng.normal(0, 0.02, 3)), rng.normal(0, 0.0015, 3))
        fit = register_to_model(visible_cloud(letter, true, rng), piece_model(letter), initial)
        errors.append(np.linalg.norm(fit.pose[:3, 3] - true[:3, 3]))
        assert fit.inlier_fraction > 0.95 and fit.rms < 0.002
    assert np.median(errors) < 0.0004 and np.percentile(errors, 90) < 0.001


def test_covariance_is_positive_and_shrinks_with_more_points():
    rng = np.random.default_rng(0)
    true = make_transform(from_rotvec([0.0, 0.0, 0.4]), [0.3, 0.3, 0.02])
    model = piece_model("L")
    few = register_to_model(visible_cloud("L", true, rng, 100), model, true)
    many = register_to_model(visible_cloud("L", true, rng, 1600), model, true)
    for fit in (few, many):
        assert np.all(np.linalg.eigvalsh(fit.covariance) > 0)
    assert np.trace(many.covariance[:3, :3]) < 0.5 * np.trace(few.covariance[:3, :3])


def test_points_off_the_model_lower_the_inlier_fraction():
    rng = np.random.default_rng(1)
    true = make_transform(np.eye(3), [0.3, 0.3, 0.02])
    points = visible_cloud("T", true, rng)
    clutter = rng.uniform([0.25, 0.25, 0.0], [0.35, 0.35, 0.06], (300, 3))
    fit = register_to_model(np.concatenate([points, clutter]), piece_model("T"), true)
    assert fit.inlier_fraction < 0.85
    assert np.linalg.norm(fit.pose[:3, 3] - true[:3, 3]) < 0.001
