"""PNG plots of the paper's training figures from a run's metrics.csv: success per episode (rolling),
reward per episode, reward histogram, loss and epsilon."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np


def _rolling(values: np.ndarray, window: int) -> np.ndarray:
    if len(values) == 0:
        return values
    kernel = np.ones(min(window, len(values))) / min(window, len(values))
    return np.convolve(values, kernel, mode="valid")


def plot_training(metrics_csv: str | Path, out_dir: str | Path, window: int = 200) -> list[Path]:
    """Write training_{success,reward,reward_hist,loss,epsilon}.png next to the metrics; returns the paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with Path(metrics_csv).open() as handle:
        rows = list(csv.DictReader(handle))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    def column(name: str) -> np.ndarray:
        return np.array([float(r[name]) if r[name] not in ("", "nan") else np.nan for r in rows])

    episode, success, reward = column("episode"), column("success"), column("reward")
    loss, epsilon, level = column("loss"), column("epsilon"), column("level")
    figures = {
        "training_success.png": ("rolling success", lambda ax: (
            ax.plot(episode[len(episode) - len(_rolling(success, window)):], _rolling(success, window)),
            ax.plot(episode, level / 3.0, alpha=0.4, label="level / 3"), ax.legend())),
        "training_reward.png": ("reward per episode", lambda ax: (
            ax.plot(episode, reward, ",", alpha=0.3),
            ax.plot(episode[len(episode) - len(_rolling(reward, window)):], _rolling(reward, window)))),
        "training_reward_hist.png": ("reward histogram", lambda ax: ax.hist(reward, bins=60)),
        "training_loss.png": ("mean loss per episode", lambda ax: ax.plot(episode, loss, ",")),
        "training_epsilon.png": ("epsilon", lambda ax: ax.plot(episode, epsilon)),
    }
    paths = []
    for name, (title, draw) in figures.items():
        fig, ax = plt.subplots(figsize=(6, 3.5))
        draw(ax)
        ax.set_title(title)
        ax.set_xlabel("reward" if name == "training_reward_hist.png" else "episode")
        fig.tight_layout()
        fig.savefig(out / name, dpi=100)
        plt.close(fig)
        paths.append(out / name)
    return paths
