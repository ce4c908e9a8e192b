"""An animated GIF of a plan: ``python -m agents.animation --scenario masts8 --trajectory
helix --planner receding --out docs/masts8.gif``.

Each frame is the envs' renderer (:class:`cable_envs.envs.rendering.Renderer`: a spatial
team's top and side views), the payload at pose ``t`` and the team at the plan's ``q[t]``.
The file is written atomically (a temporary file, then renamed).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from cable_envs.envs.rendering import Renderer

from .base import rollout
from .task import Task, make_task

__all__ = ["save_gif"]


def save_gif(task: Task, q: NDArray[np.float64], out: str | Path, fps: int = 10,
             stride: int = 1, size_px: int = 360) -> Path:
    """Write the plan ``q (T, dof)`` along ``task``'s path as a GIF at ``out``."""
    from PIL import Image

    if q.shape != (task.T, task.m):
        raise ValueError(f"save_gif: q must have shape ({task.T}, {task.m}), got {q.shape}")
    if stride < 1 or fps < 1:
        raise ValueError(f"save_gif: stride and fps must be >= 1, got {stride}, {fps}")
    tf = task.scenario.tension_factor(task.trajectory, q)
    r = Renderer(task.scenario, "rgb_array", size_px)
    frames = [Image.fromarray(r.draw(task.trajectory[t], q[t], task.trajectory[t:], t, tf[t]))
              for t in range(0, task.T, stride)]
    r.close()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp")
    frames[0].save(tmp, format="GIF", save_all=True, append_images=frames[1:],
                   duration=int(1000 * stride / fps), loop=0, optimize=True)
    os.replace(tmp, out)
    return out


def main(argv: list[str] | None = None) -> int:
    from . import make_planner

    p = argparse.ArgumentParser(prog="python -m agents.animation", description=__doc__)
    p.add_argument("--scenario", default="masts8")
    p.add_argument("--trajectory", default="helix")
    p.add_argument("--T", type=int, default=None, help="poses of a named trajectory")
    p.add_argument("--planner", default="receding")
    p.add_argument("--stride", type=int, default=2, help="every stride-th pose is a frame")
    p.add_argument("--out", default="results/plan.gif")
    args = p.parse_args(argv)
    task = make_task(args.trajectory, args.scenario, T=args.T)
    res = rollout(make_planner(args.planner), task)
    print(f"{args.planner} on {args.scenario}/{args.trajectory}: mean TF "
          f"{res.metrics.mean_tf:.3f}; wrote {save_gif(task, res.plan.q, args.out, stride=args.stride)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
