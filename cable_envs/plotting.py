"""Drawing a configuration with matplotlib: each robot as its kind draws it, cables, payload, TF."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .model import Scenario
from .model.closure import tension_factor
from .model.scenario import pulling_map_from

__all__ = ["draw_configuration", "draw_spatial_configuration", "pyplot"]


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


#: the box's twelve edges, as pairs of corner indices (corner i: bit 0 +x, 1 +y, 2 +z)
_BOX_EDGES = [(a, b) for a in range(8) for b in range(8) if a < b and bin(a ^ b).count("1") == 1]


def draw_spatial_configuration(axes, scenario: Scenario, pose: ArrayLike, base: ArrayLike,
                               title: str | None = None) -> float:
    """Draw a spatial configuration as a top view (x, y) on ``axes[0]`` and a side view
    (x, z) on ``axes[1]``: the arena, what each robot stands on (its kind's
    ``draw_views``: a rail, a mast and its floor region), the winches in their kind's mark,
    the cables coloured by tension (grey dashed without wrench closure) and the payload's
    box. Returns the TF."""
    import matplotlib.pyplot as plt

    pose = scenario.check_poses(pose)
    base = scenario.check_base(base)
    tf, _, f = scenario.closure(pose[None], base[None])
    tf, f = float(tf[0]), f[0]
    winches = scenario.winch_positions(base)
    att = scenario.attachment_world(pose)
    corners = scenario.payload.world_outline(pose)
    a = scenario.arena
    cmap = plt.get_cmap("viridis")
    for ax, (i, j), names in zip(axes, ((0, 1), (0, 2)), (("x", "y"), ("x", "z"))):
        lo_i, hi_i, lo_j, hi_j = a[2 * i], a[2 * i + 1], a[2 * j], a[2 * j + 1]
        ax.add_patch(plt.Rectangle((lo_i, lo_j), hi_i - lo_i, hi_j - lo_j, fill=False, ec="0.7",
                                   lw=0.8, ls=":"))
        for e0, e1 in _BOX_EDGES:
            ax.plot(corners[[e0, e1], i], corners[[e0, e1], j], color="tab:brown", lw=1)
        ax.plot(pose[i], pose[j], marker="+", color="k", ms=8)
        for k, robot in enumerate(scenario.robots):
            w, p = winches[k], att[k]
            if tf > 0:
                ax.plot([w[i], p[i]], [w[j], p[j]], color=cmap(f[k]), lw=1.6)
            else:
                ax.plot([w[i], p[i]], [w[j], p[j]], color="0.5", lw=1.0, ls="--")
            marker, colour, size = robot.marker
            ax.plot(w[i], w[j], marker=marker, color=colour, ms=size * 0.8)
        ax.set_aspect("equal")
        ax.set_xlabel(f"{names[0]} (m)", fontsize=8)
        ax.set_ylabel(f"{names[1]} (m)", fontsize=8)
        ax.tick_params(labelsize=7)
    for robot, sl in zip(scenario.robots, scenario.robot_slices):
        robot.draw_views(tuple(axes), base[sl])
    for ax, (i, j) in zip(axes, ((0, 1), (0, 2))):
        pts = np.vstack([winches[:, [i, j]], [[a[2 * i], a[2 * j]], [a[2 * i + 1], a[2 * j + 1]]],
                         *[r.reach()[:, [i, j]] for r in scenario.robots if len(r.reach())]])
        pad = 0.05 * np.ptp(pts, axis=0).max()
        ax.set_xlim(pts[:, 0].min() - pad, pts[:, 0].max() + pad)
        ax.set_ylim(pts[:, 1].min() - pad, pts[:, 1].max() + pad)
    label = f"TF = {tf:.3f}" if tf > 0 else "TF = -1 (no wrench closure)"
    axes[0].set_title("top", fontsize=8)
    axes[1].set_title("side", fontsize=8)
    axes[0].figure.suptitle(f"{title}: {label}" if title else label, fontsize=9)
    return tf
