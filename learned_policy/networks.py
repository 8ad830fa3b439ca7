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
"afterstate" (`AfterstateNetwork`) is not a head on a state-only trunk: it scores each legal (state,
action) pair with one MLP that sees the placement's cells, so it learns the value of what is left.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

HEAD_KINDS: tuple[str, ...] = ("flat", "split", "cells", "afterstate")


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

    def q_taken(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """Q(s_i, a_i) for a batch, shape (B,)."""
        return self(obs).gather(1, actions[:, None])[:, 0]

    def q_masked(self, obs: torch.Tensor, mask: torch.Tensor, fill: float) -> torch.Tensor:
        """(B, n_actions) Q where `mask`, `fill` elsewhere."""
        return self(obs).masked_fill(~mask, fill)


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

    def q_masked(self, obs: np.ndarray, legal: np.ndarray) -> np.ndarray:
        """(n_actions,) Q on the legal actions (bool mask), -inf elsewhere."""
        return np.where(legal, self.q_values(obs), -np.inf)

    def best(self, obs: np.ndarray, legal: np.ndarray) -> int:
        """Index of the legal action (bool mask, at least one set) with the highest Q."""
        return int(np.argmax(np.where(legal, self.q_values(obs), -np.inf)))


class AfterstateNetwork(nn.Module):
    """Q(s, a) from the state and the placement together: an MLP over [obs(s), cells(a), piece(a)].

    Occupancy after the placement is obs + cells(a), so the first layer sees the afterstate linearly and
    the rest of the net learns whether what is left can still be filled: a property of one state that
    every action leading there shares. The first layer splits into W_s obs(s) + E[a] (E precomputed for
    the 688 actions), so only legal (state, action) pairs are ever evaluated.
    """

    def __init__(self, obs_dim: int, hidden: tuple[int, ...], action_inputs: np.ndarray) -> None:
        super().__init__()
        if len(hidden) < 1:
            raise ValueError("the afterstate network needs at least one hidden layer")
        self.state_in = nn.Linear(obs_dim, hidden[0])
        self.action_in = nn.Linear(action_inputs.shape[1], hidden[0], bias=False)
        layers: list[nn.Module] = []
        width = hidden[0]
        for size in hidden[1:]:
            layers += [nn.Linear(width, size), nn.ReLU()]
            width = size
        layers.append(nn.Linear(width, 1))
        self.rest = nn.Sequential(*layers)
        self.register_buffer("action_inputs", torch.as_tensor(action_inputs, dtype=torch.float32), persistent=False)
        self.n_actions = len(action_inputs)

    def pairs(self, obs: torch.Tensor, rows: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """Q of the (obs[rows[i]], action[i]) pairs, shape (n,)."""
        base = self.state_in(obs)
        if len(actions) > self.n_actions:
            emb = self.action_in(self.action_inputs)[actions]
        else:
            emb = self.action_in(self.action_inputs[actions])
        return self.rest(torch.relu(base[rows] + emb))[:, 0]

    def q_taken(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """Q(s_i, a_i) for a batch, shape (B,)."""
        return self.pairs(obs, torch.arange(len(obs)), actions)

    def q_masked(self, obs: torch.Tensor, mask: torch.Tensor, fill: float) -> torch.Tensor:
        """(B, n_actions) Q on the legal pairs of `mask`, `fill` elsewhere."""
        rows, actions = torch.nonzero(mask, as_tuple=True)
        out = torch.full(mask.shape, fill, dtype=torch.float32)
        if len(rows):
            out = out.index_put((rows, actions), self.pairs(obs, rows, actions))
        return out

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Q for every action (evaluates all 688 pairs per state: for tests and diagnostics)."""
        return self.q_masked(obs, torch.ones(len(obs), self.n_actions, dtype=torch.bool), 0.0)


def afterstate_inputs(action_piece: np.ndarray, action_cells: np.ndarray) -> np.ndarray:
    """(n, 34) float32 per-action inputs: the 27 cells it fills and its piece one-hot."""
    out = np.zeros((len(action_piece), 27 + 7), dtype=np.float32)
    for k, cells in enumerate(action_cells):
        out[k, cells[cells >= 0]] = 1.0
        out[k, 27 + int(action_piece[k])] = 1.0
    return out


class NumpyAfterstatePolicy:
    """A numpy copy of an AfterstateNetwork for batch-1 decisions over the legal actions only."""

    def __init__(self, net: AfterstateNetwork) -> None:
        self.state_w = net.state_in.weight.detach().numpy().T.astype(np.float32)
        self.state_b = net.state_in.bias.detach().numpy().astype(np.float32)
        with torch.no_grad():
            self.embedding = np.ascontiguousarray(net.action_in(net.action_inputs).numpy(), dtype=np.float32)
        linears = [m for m in net.rest if isinstance(m, nn.Linear)]
        self.weights = [(m.weight.detach().numpy().T.astype(np.float32), m.bias.detach().numpy().astype(np.float32))
                        for m in linears]

    def q_legal(self, obs: np.ndarray, legal: np.ndarray) -> np.ndarray:
        """Q of the compact actions `legal` (index array) in one observation."""
        h = self.embedding[legal]
        h += obs.astype(np.float32, copy=False) @ self.state_w + self.state_b
        np.maximum(h, 0.0, out=h)
        for w, b in self.weights[:-1]:
            h = h @ w
            h += b
            np.maximum(h, 0.0, out=h)
        w, b = self.weights[-1]
        return (h @ w)[:, 0] + b[0]

    def best(self, obs: np.ndarray, legal: np.ndarray) -> int:
        """Index of the legal action (bool mask, at least one set) with the highest Q."""
        idx = np.flatnonzero(legal)
        return int(idx[np.argmax(self.q_legal(obs, idx))])

    def q_values(self, obs: np.ndarray) -> np.ndarray:
        """Q for all 688 inside actions."""
        return self.q_legal(obs, np.arange(len(self.embedding)))

    def q_masked(self, obs: np.ndarray, legal: np.ndarray) -> np.ndarray:
        """(688,) Q on the legal actions (bool mask), -inf elsewhere."""
        out = np.full(len(self.embedding), -np.inf, dtype=np.float32)
        idx = np.flatnonzero(legal)
        out[idx] = self.q_legal(obs, idx)
        return out


def numpy_policy(net: nn.Module) -> NumpyPolicy | NumpyAfterstatePolicy:
    """The numpy decision copy of a Q-network of either kind."""
    return NumpyAfterstatePolicy(net) if isinstance(net, AfterstateNetwork) else NumpyPolicy(net)
