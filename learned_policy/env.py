"""The assembly MDP as a Gymnasium environment with legal-action masks (registered as `SomaAssembly-v0`).

Actions are the fixed 2,484 cube actions (world_model.puzzle.action_space): piece orientation * 27 +
anchor. `order="random"` (the paper): pieces arrive in uniformly random order and the mask only allows
the current piece; `order="agent"`: the agent also chooses which remaining piece goes next, so the mask
allows every remaining piece. An episode ends on completion, on a dead end (no legal action), or on an
illegal action (possible only when the agent ignores the mask; it gets `RewardConfig.invalid`).
The observation layout is in learned_policy.observation.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from learned_policy.action_tables import FULL, action_tables
from learned_policy.curriculum import ALL_PIECES, start_state
from learned_policy.masks import PAPER_MASK, MaskConfig, legal_mask
from learned_policy.observation import OBS_DIM, encode_observation
from learned_policy.reward import PAPER_REWARD, PlacementHistory, RewardConfig, advance_history, reward_terms

ENV_ID = "SomaAssembly-v0"
ORDERS: tuple[str, ...] = ("random", "agent")


class SomaAssemblyEnv(gym.Env):
    """Place Soma pieces into the 3x3x3 cube; info carries `action_mask` and the reward terms."""

    metadata = {"render_modes": ["ansi"]}

    def __init__(self, order: str = "random", level: int = 3, mask: MaskConfig = PAPER_MASK,
                 reward: RewardConfig = PAPER_REWARD, render_mode: str | None = None) -> None:
        if order not in ORDERS:
            raise ValueError(f"order must be one of {ORDERS}, got {order!r}")
        self.order, self.level, self.mask_config, self.reward_config = order, level, mask, reward
        self.render_mode = render_mode
        self.observation_space = spaces.Box(0.0, 1.0, shape=(OBS_DIM,), dtype=np.float32)
        self.action_space = spaces.Discrete(len(action_tables().bits))
        self.occupancy, self.remaining, self.current = 0, ALL_PIECES, -1
        self.history = PlacementHistory()
        self._mask = np.zeros(self.action_space.n, dtype=bool)

    # --- Gymnasium API -------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode at `options["level"]` (default: the env's level)."""
        super().reset(seed=seed)
        level = int((options or {}).get("level", self.level))
        self.occupancy, self.remaining = start_state(level, self.np_random, mask=self.mask_config, order=self.order)
        self.history = PlacementHistory()
        self._draw_current()
        self._mask = self._compute_mask()
        return self._obs(), self._info(dead_end=not self._mask.any())

    def step(self, action):
        """Place one piece; reward = the shaped terms (+ completion), or `invalid` for an illegal action."""
        a = int(action)
        if not self._mask[a]:
            return self._obs(), self.reward_config.invalid, True, False, self._info(invalid=True)
        t = action_tables()
        terms = reward_terms(self.occupancy, a, self.history, self.reward_config)
        self.history = advance_history(self.history, a)
        self.occupancy |= int(t.bits[a])
        self.remaining &= ~(1 << int(t.piece[a]))
        self._draw_current()
        self._mask = self._compute_mask()
        success = self.occupancy == FULL
        dead_end = not success and not self._mask.any()
        info = self._info(terms=terms, success=success, dead_end=dead_end)
        return self._obs(), float(sum(terms.values())), success or dead_end, False, info

    def action_masks(self) -> np.ndarray:
        """Legal actions of the current state (sb3-contrib's MaskablePPO convention)."""
        return self._mask.copy()

    def render(self) -> str | None:
        """Text picture of the three layers (z = 0 first), '#' filled, '.' empty."""
        if self.render_mode != "ansi":
            return None
        rows = []
        for y in range(3):
            rows.append("   ".join("".join("#" if self.occupancy >> (x + 3 * y + 9 * z) & 1 else "."
                                           for x in range(3)) for z in range(3)))
        return "\n".join(rows)

    # --- internals ------------------------------------------------------------------------------
    def _draw_current(self) -> None:
        if self.order == "agent" or self.remaining == 0:
            self.current = -1
            return
        left = [p for p in range(7) if self.remaining >> p & 1]
        self.current = int(left[self.np_random.integers(len(left))])

    def _compute_mask(self) -> np.ndarray:
        return legal_mask(self.occupancy, self.remaining, self.current, self.mask_config)

    def _obs(self) -> np.ndarray:
        return encode_observation(self.occupancy, self.remaining, self.current)

    def _info(self, terms: dict[str, float] | None = None, success: bool = False, dead_end: bool = False,
              invalid: bool = False) -> dict[str, Any]:
        return {
            "action_mask": self._mask.copy(), "reward_terms": terms or {}, "success": success,
            "dead_end": dead_end, "invalid": invalid, "pieces_left": int(self.remaining).bit_count(),
            "current_piece": self.current,
        }


def register_env() -> None:
    """Register `SomaAssembly-v0` with Gymnasium (idempotent)."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="learned_policy.env:SomaAssemblyEnv")


register_env()
