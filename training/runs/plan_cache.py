"""A disk cache of expert plans for behaviour cloning (``[pretrain] plan_cache``).

The DP expert costs about a second per demonstration, while everything else about a
warm start (the observation layout, the network, the DAgger rounds) is cheap to change.
A plan depends only on the trajectory, the start and the limits, not on what the policy
observes, so runs that differ in the observation or the network can share one set of
plans: the cache keeps, per demonstration seed, the trajectory and the expert's positions,
and a later run replays them through its own environment instead of re-planning.

The file name holds a hash of everything a plan depends on (the expert, its grid, the
scenario and its file's contents, trajectory length, ``dt``, ``v_max``, the pace ranges),
so a changed setting never reads a stale plan. Files are written atomically.
"""

from __future__ import annotations

import hashlib
import io
import json
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from cable_envs.io import atomic_write_bytes

__all__ = ["PLAN_KEYS", "PlanCache"]

#: the env options a plan depends on (the rest only change what the policy sees or earns)
PLAN_KEYS = ("scenario", "trajectory_length", "dt", "v_max", "payload_max_speed",
             "payload_max_turn_rate", "payload_tempo")


def _key(cfg) -> dict:
    env = cfg.env_config
    key = {k: getattr(env, k) for k in PLAN_KEYS}
    scen = Path(str(env.scenario))
    if scen.is_file():  # a scenario file: its contents, not just its name
        key["scenario_sha256"] = hashlib.sha256(scen.read_bytes()).hexdigest()
    key.update(expert=cfg.pretrain.expert, dp_points=cfg.pretrain.dp_points)
    if cfg.pretrain.expert_rivals:  # (absent by default: the caches made before it still load)
        key["expert_rivals"] = list(cfg.pretrain.expert_rivals)
    if env.random_starts:  # a plan starts where its episode does (absent by default, as above)
        key["random_starts"] = env.random_starts
    return key


class PlanCache:
    """Expert plans ``seed -> (trajectory (T, 3), positions (T, m))`` in one ``.npz``
    (``T`` may differ from plan to plan).

    Parameters
    ----------
    folder : path
        Where the cache files live (created on the first save).
    cfg : TrainConfig
        The run: its env options and ``[pretrain]`` expert make the cache key.
    """

    def __init__(self, folder: str | Path, cfg) -> None:
        self.key = _key(cfg)
        text = json.dumps(self.key, sort_keys=True, default=list)
        digest = hashlib.sha256(text.encode()).hexdigest()[:16]
        self.path = Path(folder) / f"{cfg.pretrain.expert}-{digest}.npz"
        self._text = text
        self.plans: dict[int, tuple[NDArray, NDArray]] = {}
        self.loaded = 0
        self._dirty = False
        if self.path.exists():
            self._load()

    def _load(self) -> None:
        try:
            with np.load(self.path, allow_pickle=False) as d:
                if str(d["key"]) != self._text:
                    raise ValueError("its key does not match this run's")
                # plans of several lengths are padded to the longest (files from before
                # "lengths" hold one length)
                lengths = (d["lengths"] if "lengths" in d.files
                           else [d["trajectories"].shape[1]] * len(d["seeds"]))
                for s, n, tr, tk in zip(d["seeds"], lengths, d["trajectories"], d["tracks"]):
                    self.plans[int(s)] = (tr[:n], tk[:n])
        except (OSError, KeyError, ValueError, EOFError) as exc:
            raise ValueError(f"plan cache {self.path} is unreadable ({exc}); delete it to "
                             "re-plan") from None
        self.loaded = len(self.plans)

    def get(self, seed: int) -> tuple[NDArray, NDArray] | None:
        return self.plans.get(int(seed))

    def put(self, seed: int, trajectory: NDArray, track: NDArray) -> None:
        self.plans[int(seed)] = (np.asarray(trajectory, np.float64), np.asarray(track, np.float64))
        self._dirty = True

    def save(self) -> None:
        """Write the cache if it gained plans (atomically: a crash keeps the old file)."""
        if not self._dirty:
            return
        seeds = sorted(self.plans)
        lengths = np.array([len(self.plans[s][0]) for s in seeds], np.int64)

        def padded(i: int) -> NDArray:  # NaN past each plan's end
            out = np.full((len(seeds), int(lengths.max()), self.plans[seeds[0]][i].shape[1]), np.nan)
            for row, s in enumerate(seeds):
                out[row, : lengths[row]] = self.plans[s][i]
            return out

        buf = io.BytesIO()
        np.savez(buf, key=np.array(self._text), seeds=np.array(seeds, np.int64),
                 lengths=lengths, trajectories=padded(0), tracks=padded(1))
        atomic_write_bytes(self.path, buf.getvalue())
        self._dirty = False
