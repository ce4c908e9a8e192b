"""The loads figure: where a loaded team can hold its payload, a pose that needs a
reconfiguration, and the tensions in N along a path (``cable-envs figures --only loads``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from cable_envs.io import save_figure, write_csv
from cable_envs.model import Scenario
from cable_envs.plotting import draw_configuration, pyplot

from .base import rollout
from .cascaded import CascadedPlanner
from .task import make_task

__all__ = ["fig_loads"]


def fig_loads(scenario: Scenario, out: Path, trajectory: str | Path | ArrayLike = "fast_eight",
              n: int = 41) -> list[Path]:
    """(a) The wrench-feasible workspace at mid-range: the capacity margin of the payload at
    rest (heading 0) over its positions; (b, c) the first pose of ``trajectory`` that is
    infeasible at mid-range, and the configuration the cascaded optimisation (on the
    margin) holds it with; (d) every cable's tension in N along the path, both ways."""
    if not np.all(np.isfinite(scenario.tension_limits[1])):
        raise ValueError(f"the loads figure needs a scenario with tension limits; "
                         f"{scenario.name!r} has none (try paper_vertical or tow3)")
    plt = pyplot()
    xmin, xmax, ymin, ymax = scenario.arena
    X, Y = np.meshgrid(np.linspace(0.6 * xmin, 0.6 * xmax, n), np.linspace(0.6 * ymin, 0.6 * ymax, n))
    poses = np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)])
    rest = scenario.required_wrench(np.zeros((3, 3)), 0.1)[1]  # the payload at rest
    margin = scenario.capacity_margin(poses, scenario.q_mid[None], rest).reshape(X.shape)

    task = make_task(trajectory, scenario, objective="margin")
    static = np.tile(task.q_start, (task.T, 1))
    planned = rollout(CascadedPlanner(), task).plan.q
    feas_static = scenario.feasible(task.trajectory, static, task.wrench)
    feas_planned = scenario.feasible(task.trajectory, planned, task.wrench)
    bad = np.flatnonzero(~feas_static & feas_planned)
    t = int(bad[0]) if len(bad) else int(np.argmin(task.path_score(static)))
    f_static = scenario.tensions(task.trajectory, static, task.wrench)
    f_planned = scenario.tensions(task.trajectory, planned, task.wrench)

    fig, axes = plt.subplots(1, 4, figsize=(18, 4.4), constrained_layout=True)
    lim = float(np.nanmax(np.abs(margin[np.isfinite(margin)])))
    im = axes[0].pcolormesh(X, Y, np.clip(margin, -lim, lim), cmap="RdYlGn", vmin=-lim, vmax=lim,
                            shading="auto")
    axes[0].contour(X, Y, margin, levels=[0.0], colors="k", linewidths=1.2)
    fig.colorbar(im, ax=axes[0], label="capacity margin, N (>= 0: feasible)", shrink=0.85)
    axes[0].set_aspect("equal")
    axes[0].set_title(f"(a) {scenario.name}: at rest, mid-range", fontsize=9)
    for ax, q, label, feas in ((axes[1], static, "(b) mid-range", feas_static[t]),
                               (axes[2], planned, "(c) reconfigured (cascaded, margin)",
                                feas_planned[t])):
        draw_configuration(ax, scenario, task.trajectory[t], q[t], show_tf=False)
        mg = scenario.capacity_margin(task.trajectory[t], q[t], task.wrench[t])[0]
        ax.set_title(f"{label}, pose {t}\n{'feasible' if feas else 'infeasible'}: margin "
                     f"{mg:.1f} N", fontsize=9)
    time = np.arange(task.T) * task.dt
    for j, r in enumerate(scenario.robots):
        line = axes[3].plot(time, f_planned[:, j], lw=1.6, label=f"{r.name} (planned)")[0]
        axes[3].plot(time, f_static[:, j], lw=0.9, ls="--", color=line.get_color())
    fmin, fmax = scenario.tension_limits
    for v in (fmin.max(), fmax.min()):
        axes[3].axhline(v, color="0.4", lw=0.8, ls=":")
    axes[3].set_xlabel("t [s]")
    axes[3].set_ylabel("tension [N] (dashed: mid-range; gaps: infeasible)")
    axes[3].set_title(f"(d) tensions along {task.name}: feasible {feas_static[1:].mean():.0%} "
                      f"-> {feas_planned[1:].mean():.0%}", fontsize=9)
    axes[3].legend(fontsize=7)
    out = Path(out)
    png = save_figure(fig, out / f"fig_loads_{scenario.name}.png")
    plt.close(fig)
    csv = out / f"fig_loads_{scenario.name}.csv"
    header = ["t", "feasible_mid", "feasible_planned",
              *[f"tension_mid_{r.name}" for r in scenario.robots],
              *[f"tension_planned_{r.name}" for r in scenario.robots]]
    rows = [[float(time[k]), bool(feas_static[k]), bool(feas_planned[k]), *f_static[k], *f_planned[k]]
            for k in range(task.T)]
    write_csv(csv, header, rows)
    return [png, csv]
