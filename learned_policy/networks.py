"""Q-networks over the fixed 2,484-action cube space: an MLP trunk and one of three heads.

Networks score only the 688 actions that lie inside the cube (`action_tables().compact`); the other
1,796 of the 2,484 can never be legal. Every head is a linear map from the trunk to a few "action
feature" values followed by a fixed 0/1 matrix: Q(s, a) = sum_k out(s)[index[a, k]]. That gives
- "flat":       one output per action (index[a] = a);
- "split":      the paper's additive decomposition Q_ori(s, o) + Q_pos(s, p) (92 + 27 outputs);
- "cells":      Q_ori + Q_pos + one value per (piece, covered cell), so actions that cover the same
                cells with the same piece share what they learn (27 * 7 extra outputs).
The sum is a matmul with a fixed 0/1 matrix (faster on a CPU than a gather, forward and backward);
a padding index points at a zero row, so actions with fewer terms need no special case.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

HEAD_KINDS: tuple[str, ...] = ("flat", "split", "cells")


@dataclass(frozen=True)
class ActionFeatures:
    """The per-action gather table of one head: `index` (n_actions, k) into outputs 0..n_outputs (pad)."""

    n_outputs: int
    index: np.ndarray


def action_features(
    kind: str, action_piece: np.ndarray, action_orientation: np.ndarray, action_anchor: np.ndarray,
    action_cells: np.ndarray,
) -> ActionFeatures:
    """Build the gather table for head `kind` from the action-space arrays (cells: (n, 4), -1 = none)."""
    n_actions = len(action_piece)
    n_orientations = int(action_orientation.max()) + 1
    if kind == "flat":
        return ActionFeatures(n_actions, np.arange(n_actions, dtype=np.int64)[:, None])
    split = np.stack([action_orientation, n_orientations + action_anchor], axis=1).astype(np.int64)
    if kind == "split":
        return ActionFeatures(n_orientations + 27, split)
    if kind == "cells":
        base = n_orientations + 27
        pad = base + 27 * 7
        cell_terms = np.where(action_cells >= 0, base + action_piece[:, None] * 27 + action_cells, pad)
        return ActionFeatures(pad, np.concatenate([split, cell_terms], axis=1).astype(np.int64))
    raise ValueError(f"unknown head kind {kind!r}; expected one of {HEAD_KINDS}")


def is_flat(features: ActionFeatures) -> bool:
    """Whether the head has exactly one output per action (no combining needed)."""
    return features.index.shape[1] == 1 and features.n_outputs == len(features.index)


def combine_matrix(features: ActionFeatures) -> np.ndarray:
    """(n_outputs, n_actions) float32 0/1 matrix M with Q = out @ M (padding entries dropped)."""
    n_actions = len(features.index)
    m = np.zeros((features.n_outputs + 1, n_actions), dtype=np.float32)
    for k in range(features.index.shape[1]):
        np.add.at(m, (features.index[:, k], np.arange(n_actions)), 1.0)
    return m[: features.n_outputs]


class QNetwork(nn.Module):
    """MLP trunk + feature head (+ optional dueling value stream); forward gives Q for every action."""

    def __init__(self, obs_dim: int, hidden: tuple[int, ...], features: ActionFeatures, dueling: bool,
                 dropout: float = 0.0) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        width = obs_dim
        for size in hidden:
            layers += [nn.Linear(width, size), nn.ReLU()]
            if dropout > 0:
                layers.append(nn.Dropout(dropout))
            width = size
        self.trunk = nn.Sequential(*layers)
        self.head = nn.Linear(width, features.n_outputs)
        self.value = nn.Linear(width, 1) if dueling else None
        self.register_buffer("index", torch.as_tensor(features.index, dtype=torch.long), persistent=False)
        self.register_buffer("combine", torch.as_tensor(combine_matrix(features)), persistent=False)
        self.n_outputs = features.n_outputs
        self.flat = is_flat(features)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Q-values of shape (batch, n_actions); masking is the caller's job."""
        h = self.trunk(obs)
        out = self.head(h)
        q = out if self.flat else out @ self.combine
        if self.value is not None:
            q = self.value(h) + q - q.mean(dim=1, keepdim=True)
        return q


class NumpyPolicy:
    """A numpy copy of a QNetwork's forward pass for batch-1 decisions (no torch dispatch overhead).

    The head, the fixed combining matrix and the dueling stream are all linear after the trunk, so they
    fold into one (hidden, n_actions) matrix: Q = h @ W + b exactly.
    """

    def __init__(self, net: QNetwork) -> None:
        # Dropout layers are the identity at inference, so only the Linear layers are copied.
        self.weights = [(m.weight.detach().numpy().T.astype(np.float32), m.bias.detach().numpy().astype(np.float32))
                        for m in net.trunk if isinstance(m, nn.Linear)]
        head_w = net.head.weight.detach().double().numpy().T
        head_b = net.head.bias.detach().double().numpy()
        if not net.flat:
            combine = net.combine.double().numpy()
            head_w, head_b = head_w @ combine, head_b @ combine
        if net.value is not None:
            head_w = head_w - head_w.mean(axis=1, keepdims=True) + net.value.weight.detach().double().numpy().T
            head_b = head_b - head_b.mean() + float(net.value.bias.detach()[0])
        self.final_w = np.ascontiguousarray(head_w, dtype=np.float32)
        self.final_b = head_b.astype(np.float32)

    def q_values(self, obs: np.ndarray) -> np.ndarray:
        """Q for every action of one observation (1-D float32 array in, 1-D out)."""
        h = obs.astype(np.float32, copy=False)
        for w, b in self.weights:
            h = np.maximum(h @ w + b, 0.0)
        return h @ self.final_w + self.final_b
