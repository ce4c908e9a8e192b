"""``[soup]``: several RL fine-tunes of one warm start, averaged into one policy.

PPO fine-tuning of a cloned policy varies a lot from seed to seed (validation mean TF
0.678 to 0.698 over five seeds of ``ppo_bc``), and choosing the best seed on validation
paths spends those paths. Fine-tunes of one start stay in one basin of the loss, so the
average of their weights (a "model soup", Wortsman et al., 2022) is itself a good
policy, and it scores like the best seed without choosing one. The warm start itself may
take a share of the average (WiSE-FT, Wortsman et al., 2022): cloning is the most precise
on slow paths, RL gains on the hard ones.

The average has the architecture of each ingredient, so a decision costs what one
policy's does.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["average_obs_stats", "average_state_dicts", "soup_weights"]


def soup_weights(runs: int, clone_weight: float) -> list[float]:
    """The weights of ``[clone, fine-tune 0, ..., fine-tune runs-1]`` in the average."""
    return [float(clone_weight)] + [(1.0 - float(clone_weight)) / runs] * runs


def average_state_dicts(dicts: Sequence[dict[str, Any]], weights: Sequence[float]
                        ) -> dict[str, Any]:
    """The weighted average of torch state dicts of one architecture (non-float entries,
    e.g. counters, are taken from the first)."""
    import torch

    if len(dicts) != len(weights) or not dicts:
        raise ValueError(f"soup: {len(dicts)} models and {len(weights)} weights")
    w = np.asarray(weights, dtype=float)
    if np.any(w < 0) or not np.isclose(w.sum(), 1.0):
        raise ValueError(f"soup: the weights must be >= 0 and sum to 1, got {list(weights)}")
    keys = list(dicts[0])
    for d in dicts[1:]:
        if list(d) != keys or any(d[k].shape != dicts[0][k].shape for k in keys):
            raise ValueError("soup: the models differ in architecture")
    out = {}
    for k in keys:
        if dicts[0][k].dtype.is_floating_point:
            out[k] = sum(float(wi) * d[k].detach().to(torch.float64) for wi, d in zip(w, dicts)
                         ).to(dicts[0][k].dtype)
        else:
            out[k] = dicts[0][k].clone()
    return out


def average_obs_stats(stats: Sequence[Any], weights: Sequence[float]) -> tuple[np.ndarray, np.ndarray, float]:
    """``(mean, var, count)`` of SB3 ``RunningMeanStd`` objects averaged with ``weights``
    (each ingredient's actor was trained against its own statistics; they differ little,
    all starting from the warm start's)."""
    w = np.asarray(weights, dtype=float)
    mean = sum(wi * np.asarray(s.mean, float) for wi, s in zip(w, stats))
    var = sum(wi * np.asarray(s.var, float) for wi, s in zip(w, stats))
    return mean, var, float(max(s.count for s in stats))
