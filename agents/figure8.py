"""Fig. 8 of the paper: reconfiguring the gantries along a trajectory, cascaded vs DP."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cable_envs.io import save_figure, write_csv
from cable_envs.model import Scenario
from cable_envs.plotting import draw_configuration

from .base import Result, rollout
from .cascaded import CascadedPlanner
from .dp import DPPlanner
from .task import make_task

__all__ = ["fig8", "profile"]


def profile(result: Result) -> dict[str, NDArray[np.float64]]:
    """Per-pose TF ``(T,)``, tensions ``(T, m)`` (largest 1 in closure, 0 outside) and
    cable lengths ``(T, m)`` of a result."""
    task = result.task
    ev = [task.scenario.evaluate(p, b) for p, b in zip(task.trajectory, result.plan.q)]
    tens = np.array([e.tensions if e.closed else np.zeros(task.m) for e in ev])
    return {"tf": np.array([e.tf for e in ev]), "tensions": tens,
            "lengths": np.array([e.cable_lengths for e in ev])}


def fig8(scenario: Scenario, out: Path, trajectory: str | Path | ArrayLike = "paper",
         dp_points: int = 41, instants: int = 4) -> list[Path]:
    """Path with gantries and cables at a few instants, team configurations, cable lengths,
    tensions and TF over time, for the cascaded optimiser (top) and the DP optimum."""
    from cable_envs.plotting import pyplot

    plt = pyplot()
    task = make_task(trajectory, scenario)
    results = [rollout(CascadedPlanner(), task), rollout(DPPlanner(points=dp_points), task)]
    names = scenario.robot_names
    t = np.arange(task.T) * task.dt
    fig, axes = plt.subplots(2, 5, figsize=(22, 8.5))
    rows = []
    for row, res in zip(axes, results):
        prof = profile(res)
        ax = row[0]
        picks = np.linspace(0, task.T - 1, instants).round().astype(int)
        for k in picks:  # earlier instants fainter
            draw_configuration(ax, scenario, task.trajectory[k], res.plan.q[k], show_tf=False)
        ax.plot(task.trajectory[:, 0], task.trajectory[:, 1], "k-", lw=1)
        ax.set_title(f"({res.method}) path, configurations at t = "
                     + ", ".join(f"{t[k]:.1f}" for k in picks) + " s", fontsize=9)
        for ax, data, label in ((row[1], res.plan.q, "team configuration q"),
                                (row[2], prof["lengths"], "cable length [m]"),
                                (row[3], prof["tensions"], "tension (max = 1)")):
            for j, n in enumerate(names):
                ax.plot(t, data[:, j], label=n)
            ax.set_ylabel(label)
            ax.set_xlabel("t [s]")
            ax.legend(fontsize=7)
        row[4].plot(t, prof["tf"], "k-")
        row[4].axhline(0, color="0.7", lw=0.8)
        m = res.metrics
        row[4].set_title(f"mean TF {m.mean_tf:.3f}, closure {100 * m.closure_fraction:.0f}%",
                         fontsize=9)
        row[4].set_ylabel("tension factor (-1: no closure)")
        row[4].set_xlabel("t [s]")
        for k in range(task.T):
            rows.append((res.method, k, float(t[k]), *map(float, res.plan.q[k]),
                         *map(float, prof["lengths"][k]), *map(float, prof["tensions"][k]),
                         float(prof["tf"][k])))
    fig.suptitle(f"Fig. 8: reconfiguration along '{task.name}' (top: cascaded optimiser, "
                 f"bottom: DP optimum on a {dp_points}-point grid, refined)")
    header = (["method", "step", "t"] + [f"l1_{n}" for n in names]
              + [f"length_{n}" for n in names] + [f"tension_{n}" for n in names] + ["tf"])
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    paths = [save_figure(fig, Path(out) / "fig8_trajectory.png"),
             write_csv(Path(out) / "fig8_trajectory.csv", header, rows)]
    plt.close(fig)
    return paths
