"""Masked double DQN: epsilon-greedy over legal actions only, a masked argmax/max in the target, a target
network, prioritized replay, optional dueling stream and DQfD-style large-margin loss on demonstrations.
Hyperparameters live in `DQNConfig`; `PAPER_PRESET` is the paper's table, `FAST_PRESET` ours.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np
import torch
from torch import nn

from learned_policy.action_tables import action_tables
from learned_policy.masks import PAPER_MASK, MaskConfig, legal_masks_compact
from learned_policy.networks import AfterstateNetwork, QNetwork, action_features, afterstate_inputs
from learned_policy.observation import OBS_DIM, encode_observations

NEG_INF = -1e9


@dataclass(frozen=True)
class DQNConfig:
    """Every hyperparameter of the agent and its training loop."""

    head: str = "cells"
    dueling: bool = True
    hidden: tuple[int, ...] = (256, 256)
    dropout: float = 0.0
    learning_rate: float = 5e-4
    gamma: float = 0.99
    batch_size: int = 64
    buffer_size: int = 100_000
    epsilon_start: float = 1.0
    epsilon_end: float = 0.02
    epsilon_decay_episodes: int = 5_000
    target_update_steps: int = 1_000     # gradient steps between hard target syncs
    target_update_episodes: int = 0      # if > 0, sync every that many episodes instead (the paper's way)
    warmup_episodes: int = 100
    updates_per_step: float = 1.0
    grad_clip: float = 10.0
    reward_scale: float = 0.01           # rewards are ~10-1,000: scaled so Q stays O(1)
    per_alpha: float = 0.6
    per_beta_start: float = 0.4
    per_beta_end: float = 1.0
    use_mask: bool = True                # False: the plain-DQN ablation, illegal actions are penalised
    demo_episodes: int = 0               # exact-planner demonstrations put in the replay (DQfD)
    demo_margin: float = 0.8
    demo_loss_weight: float = 1.0
    demo_margin_rows: int = 0            # > 0: the margin loss uses at most this many demo rows per batch
    demonstrator: str = "random"         # agent mode: "random", "consistent" or "exhaustive" (demonstrations.py)
    pretrain_updates: int = 0            # DQfD pre-training: updates on demonstration batches before acting
    curriculum: bool = True
    promote_threshold: float = 0.9
    promote_window: int = 200
    final_mix: float = 0.5               # at the final level, chance that an episode starts at a lower level
    symmetry_augment: bool = True        # replay batches under random gravity symmetries (augmentation.py)

    def to_dict(self) -> dict:
        """Plain dict (for checkpoints and metrics)."""
        out = asdict(self)
        out["hidden"] = list(self.hidden)
        return out


PAPER_PRESET = DQNConfig(
    head="flat", dueling=False, hidden=(512, 256), dropout=0.3, learning_rate=1e-4, gamma=0.99,
    batch_size=512, buffer_size=50_000, epsilon_start=0.9, epsilon_end=0.1, epsilon_decay_episodes=40_000,
    target_update_episodes=20, warmup_episodes=1_000, grad_clip=1.0, updates_per_step=1.0,
    symmetry_augment=False,
)
FAST_PRESET = DQNConfig()
# Agent mode: the afterstate network (networks.py). Every legal next pair is evaluated for the target, so
# the layers are narrower and the margin loss samples 16 demo rows, to keep an update near the cells head's cost.
AFTERSTATE_PRESET = replace(FAST_PRESET, head="afterstate", hidden=(128, 64), demo_margin_rows=16)
PRESETS: dict[str, DQNConfig] = {"paper": PAPER_PRESET, "fast": FAST_PRESET, "afterstate": AFTERSTATE_PRESET}


def config_from_dict(values: dict) -> DQNConfig:
    """Inverse of DQNConfig.to_dict (unknown keys are an error)."""
    values = dict(values)
    values["hidden"] = tuple(values.get("hidden", FAST_PRESET.hidden))
    return replace(FAST_PRESET, **values)


def build_network(config: DQNConfig) -> QNetwork | AfterstateNetwork:
    """A fresh Q-network for a config."""
    t = action_tables()
    c = t.compact
    if config.head == "afterstate":
        return AfterstateNetwork(OBS_DIM, config.hidden, afterstate_inputs(t.piece[c], t.cells[c]))
    features = action_features(config.head, t.piece[c], t.orientation[c], t.anchor[c], t.cells[c])
    return QNetwork(OBS_DIM, config.hidden, features, config.dueling, config.dropout)


class MaskedDQN:
    """Online + target networks, the optimiser, and the masked double-DQN update."""

    def __init__(self, config: DQNConfig, mask: MaskConfig = PAPER_MASK, seed: int = 0) -> None:
        torch.manual_seed(seed)
        self.config, self.mask = config, mask
        self.online = build_network(config)
        self.target = build_network(config)
        self.target.load_state_dict(self.online.state_dict())
        self.target.eval()
        self.optimizer = torch.optim.Adam(self.online.parameters(), lr=config.learning_rate, foreach=True)
        self.updates = 0

    @torch.inference_mode()
    def greedy(self, obs: np.ndarray, mask: np.ndarray) -> int:
        """The legal action (of the 2,484) with the highest Q."""
        compact = action_tables().compact
        self.online.eval()
        q = self.online.q_masked(torch.from_numpy(obs[None]), torch.from_numpy(mask[compact][None]), NEG_INF)
        self.online.train()
        return int(compact[int(q[0].argmax())])

    def act(self, obs: np.ndarray, mask: np.ndarray, epsilon: float, rng: np.random.Generator) -> int:
        """Epsilon-greedy over legal actions (over all actions when the mask is off)."""
        choices = mask if self.config.use_mask else action_tables().inside
        if rng.random() < epsilon:
            legal = np.flatnonzero(choices)
            return int(legal[rng.integers(len(legal))]) if len(legal) else 0
        return self.greedy(obs, choices)

    def update(self, batch: dict[str, np.ndarray], weights: np.ndarray) -> tuple[float, np.ndarray]:
        """One gradient step on a replay batch; returns (loss, |TD error| per sample)."""
        cfg = self.config
        obs = torch.from_numpy(encode_observations(batch["occ"], batch["rem"], batch["cur"]))
        next_obs = torch.from_numpy(encode_observations(batch["next_occ"], batch["next_rem"], batch["next_cur"]))
        next_mask = torch.from_numpy(
            legal_masks_compact(batch["next_occ"], batch["next_rem"], batch["next_cur"], self.mask))
        if not cfg.use_mask:
            next_mask = torch.ones_like(next_mask)
        actions = torch.from_numpy(action_tables().compact_of[batch["action"]])
        rewards = torch.from_numpy(batch["reward"].astype(np.float32)) * cfg.reward_scale
        done = torch.from_numpy(batch["done"].astype(np.float32))
        # A QNetwork's one forward serves the TD and the margin terms; the afterstate network scores pairs
        # on demand (all 688 per state would cost far more than the taken ones).
        q_all = self.online(obs) if isinstance(self.online, QNetwork) else None
        q = q_all.gather(1, actions[:, None])[:, 0] if q_all is not None else self.online.q_taken(obs, actions)
        with torch.no_grad():
            best = self.online.q_masked(next_obs, next_mask, NEG_INF).argmax(dim=1)
            next_q = self.target.q_taken(next_obs, best)
            next_q = torch.where(next_mask.any(dim=1), next_q, torch.zeros_like(next_q))
            y = rewards + cfg.gamma * (1.0 - done) * next_q
        td = y - q
        w = torch.from_numpy(weights)
        loss = (w * nn.functional.smooth_l1_loss(q, y, reduction="none")).mean()
        demo_rows = np.flatnonzero(batch["demo"])
        if cfg.demo_margin_rows > 0:
            demo_rows = demo_rows[: cfg.demo_margin_rows]  # the batch is already a random sample
        demo = torch.zeros(len(batch["demo"]), dtype=torch.bool)
        demo[torch.from_numpy(demo_rows)] = True
        if demo.any() and cfg.demo_loss_weight > 0:
            legal = torch.from_numpy(legal_masks_compact(batch["occ"][demo.numpy()], batch["rem"][demo.numpy()],
                                                         batch["cur"][demo.numpy()], self.mask))
            q_demo = (q_all[demo].masked_fill(~legal, NEG_INF) if q_all is not None
                      else self.online.q_masked(obs[demo], legal, NEG_INF))
            margin = torch.full_like(q_demo, cfg.demo_margin).scatter(1, actions[demo][:, None], 0.0)
            best_other = (q_demo + margin).max(dim=1).values
            large_margin = best_other - q[demo]
            loss = loss + cfg.demo_loss_weight * large_margin.mean()
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        nn.utils.clip_grad_norm_(self.online.parameters(), cfg.grad_clip)
        self.optimizer.step()
        self.updates += 1
        if cfg.target_update_episodes <= 0 and self.updates % cfg.target_update_steps == 0:
            self.sync_target()
        return float(loss.item()), td.detach().abs().numpy()

    def sync_target(self) -> None:
        """Copy the online weights into the target network."""
        self.target.load_state_dict(self.online.state_dict())
