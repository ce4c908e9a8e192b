"""Drawing a configuration with matplotlib: each robot as its kind draws it, cables, payload, TF."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .model import Scenario
from .model.closure import tension_factor
from .model.scenario import pulling_map_from

__all__ = ["draw_configuration", "pyplot"]


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend unless one was chosen (imported on use, so
    the envs import without matplotlib's start-up cost)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def draw_configuration(ax, scenario: Scenario, pose: ArrayLike, base: ArrayLike,
                       attachments: ArrayLike | None = None, title: str | None = None,
                       show_tf: bool = True) -> float:
    """Draw one configuration on ``ax``; cables coloured by tension. Returns its TF.

    ``attachments`` overrides the scenario's payload-frame attachment points (design
    sweeps move them); grey dashed cables mean no wrench closure.
    """
    import matplotlib.pyplot as plt

    pose = scenario.check_poses(pose)
    base = scenario.check_base(base)
    att = scenario.attachments if attachments is None else np.asarray(attachments, float)
    winches = scenario.winch_positions(base)
    P = pulling_map_from(pose, winches, att)
    tf, f = tension_factor(P, return_tensions=True)
    tf = float(tf)
    xmin, xmax, ymin, ymax = scenario.arena
    ax.add_patch(plt.Rectangle((xmin, ymin), xmax - xmin, ymax - ymin, fill=False,
                               ec="0.7", lw=0.8, ls=":"))
    for agent, sl in zip(scenario.robots, scenario.robot_slices):
        agent.draw(ax, base[sl])  # what the kind stands on: a rail, a region, a link
    c, s = np.cos(pose[2]), np.sin(pose[2])
    R = np.array([[c, -s], [s, c]])
    att_world = att @ R.T + pose[:2]
    cmap = plt.get_cmap("viridis")
    for i, agent in enumerate(scenario.robots):
        e, a = winches[i], att_world[i]
        if tf > 0:
            ax.plot([e[0], a[0]], [e[1], a[1]], color=cmap(f[i]), lw=2)
        else:
            ax.plot([e[0], a[0]], [e[1], a[1]], color="0.5", lw=1.2, ls="--")
        marker, colour, size = agent.marker  # each kind its own mark
        ax.plot(*e, marker=marker, color=colour, ms=size)
        ax.annotate(agent.name, e, textcoords="offset points", xytext=(4, 4), fontsize=8)
    outline = scenario.payload.world_outline(pose)
    ax.fill(outline[:, 0], outline[:, 1], color="tab:orange", alpha=0.45, ec="tab:brown")
    ax.plot(*pose[:2], marker="+", color="k", ms=8)
    ax.plot(att_world[:, 0], att_world[:, 1], "k.", ms=5)
    ax.set_aspect("equal")
    ax.set_xlim(xmin - 0.15, xmax + 0.15)
    ax.set_ylim(ymin - 0.15, ymax + 0.15)
    label = f"TF = {tf:.3f}" if tf > 0 else "TF = -1 (no wrench closure)"
    if title or show_tf:
        ax.set_title(f"{title}\n{label}" if title else label, fontsize=9)
    return tf
