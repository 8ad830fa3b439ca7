"""Checkpoints: one torch file with the weights, the agent config, the mask config, the order mode and how
it was trained. Loaded with `torch.load(weights_only=True)`; a wrong format, version or shape is a
`CheckpointError` with a one-line reason.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from learned_policy.agent import DQNConfig, build_network, config_from_dict
from learned_policy.masks import MaskConfig
from learned_policy.networks import QNetwork

FORMAT = "soma-masked-dqn"
VERSION = 1
CHECKPOINT_DIR = Path(__file__).parent / "checkpoints"


class CheckpointError(ValueError):
    """A checkpoint that cannot be used: not ours, another version, or weights of the wrong shape."""


def mask_to_dict(mask: MaskConfig) -> dict[str, bool]:
    """The boolean switches of a mask config (a custom grasp predicate is not stored)."""
    return {"vertical_access": mask.vertical_access, "supported": mask.supported,
            "graspable": mask.graspable, "completable": mask.completable}


def save_checkpoint(path: str | Path, net: QNetwork, config: DQNConfig, mask: MaskConfig, order: str,
                    meta: dict[str, Any]) -> Path:
    """Write a checkpoint; `meta` holds plain values (seed, command, steps, results)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().clone() for k, v in net.state_dict().items()}
    torch.save({"format": FORMAT, "version": VERSION, "config": config.to_dict(), "mask": mask_to_dict(mask),
                "order": order, "meta": meta, "state_dict": state}, path)
    return path


def load_checkpoint(path: str | Path) -> tuple[QNetwork, DQNConfig, MaskConfig, str, dict[str, Any]]:
    """(network in eval mode, config, mask config, order mode, meta) of a checkpoint file."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such checkpoint file")
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises several types for a file that is not a checkpoint
        raise CheckpointError(f"{path}: not a torch checkpoint ({type(exc).__name__}: {exc})") from None
    if not isinstance(blob, dict) or blob.get("format") != FORMAT:
        raise CheckpointError(f"{path}: not a {FORMAT} checkpoint (format={blob.get('format') if isinstance(blob, dict) else type(blob).__name__!r})")
    if blob.get("version") != VERSION:
        raise CheckpointError(f"{path}: checkpoint version {blob.get('version')!r}, expected {VERSION}")
    try:
        config = config_from_dict(blob["config"])
    except TypeError as exc:
        raise CheckpointError(f"{path}: unknown agent config ({exc})") from None
    net = build_network(config)
    try:
        net.load_state_dict(blob["state_dict"])
    except RuntimeError as exc:
        first = str(exc).strip().splitlines()
        raise CheckpointError(f"{path}: weights do not fit the network ({' '.join(first[:2])})") from None
    net.eval()
    return net, config, MaskConfig(**blob["mask"]), str(blob["order"]), dict(blob["meta"])


def shipped_checkpoint(order: str) -> Path:
    """Path of the checkpoint shipped for an order mode ("agent" or "random")."""
    return CHECKPOINT_DIR / f"dqn_{order}.pt"
