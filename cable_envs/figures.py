"""The model's figures (the paper's Figs. 4-7) as PNGs with a CSV of their numbers beside each.

Fig. 8 needs the planners and lives in :mod:`agents.figure8`; ``cable-envs figures --out DIR``
draws them all through :func:`make_figures`.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from .io import save_figure, write_csv
from .model import Scenario, load_scenario
from .model.analysis import (
    PAPER_SWEEP_POSE,
    attachment_sweep,
    base_sweep,
    optimise_design,
    workspace_map,
)
from .plotting import draw_configuration, pyplot

__all__ = ["FIGURES", "make_figures"]


def _tf_scatter(ax, X, Y, tf, size=60.0):
    """TF as marker size (paper style); red crosses where there is no wrench closure."""
    ok = tf > 0
    ax.scatter(X[ok], Y[ok], s=size * tf[ok] + 1, marker="s", c=tf[ok], cmap="viridis",
               vmin=0, vmax=1)
    ax.scatter(X[~ok], Y[~ok], s=6, marker="x", color="tab:red", lw=0.6)


def fig4(scenario: Scenario, out: Path, n: int = 41) -> list[Path]:
    """Workspace TF at mid-stroke over positions, at four orientations."""
    plt = pyplot()
    (xmin, xmax, ymin, ymax) = scenario.arena
    xs = np.linspace(xmin + 0.1, xmax - 0.1, n)
    ys = np.linspace(ymin + 0.1, ymax - 0.1, n)
    phis = np.radians([0.0, 30.0, 60.0, -30.0])
    fig, axes = plt.subplots(2, 2, figsize=(9, 9))
    rows = []
    X, Y = np.meshgrid(xs, ys)
    for ax, phi in zip(axes.ravel(), phis):
        tf = workspace_map(scenario, xs, ys, phi)
        _tf_scatter(ax, X, Y, tf, size=40.0)
        ax.set_title(f"phi = {np.degrees(phi):.0f} deg: closure on {np.mean(tf > 0):.0%}, "
                     f"max TF {tf.max():.2f}", fontsize=9)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        rows += [(float(x), float(y), float(phi), float(t))
                 for x, y, t in zip(X.ravel(), Y.ravel(), tf.ravel())]
    fig.suptitle("Fig. 4: wrench-closure workspace at mid-stroke (marker size = TF, "
                 "x = no closure)")
    paths = [save_figure(fig, out / "fig4_workspace.png"),
             write_csv(out / "fig4_workspace.csv", ["x", "y", "phi", "tf"], rows)]
    plt.close(fig)
    return paths


def fig5(scenario: Scenario, out: Path) -> list[Path]:
    """Reconfiguration illustration: (a) no closure, (b) move attachments, (c) move bases."""
    plt = pyplot()
    pose = PAPER_SWEEP_POSE
    mid = scenario.mid_base()
    by_att = optimise_design(scenario, pose, over="attachments", n_samples=2048, n_starts=4)
    by_base = optimise_design(scenario, pose, over="base", n_samples=2048, n_starts=4)
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.6))
    panels = [("(a) mid-stroke, tips", mid, scenario.attachments),
              ("(b) attachments moved", mid, by_att.attachments),
              ("(c) bases moved", by_base.base, scenario.attachments)]
    rows = []
    for ax, (title, base, att) in zip(axes, panels):
        tf = draw_configuration(ax, scenario, pose, base, att, title=title)
        winches = scenario.winch_positions(base)
        rows += [(title, a.name, *map(float, winches[i]), *map(float, att[i]), tf)
                 for i, a in enumerate(scenario.robots)]
    fig.suptitle("Fig. 5: reconfiguring a configuration into wrench closure")
    paths = [save_figure(fig, out / "fig5_reconfiguration.png"),
             write_csv(out / "fig5_reconfiguration.csv",
                       ["panel", "agent", "winch_x", "winch_y", "attach_x", "attach_y", "tf"],
                       rows)]
    plt.close(fig)
    return paths


def _sweep_figure(scenario, out, stem, title, grid, va, vb, labels, best_config):
    plt = pyplot()
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 4.8))
    j, i = np.unravel_index(np.argmax(grid), grid.shape)
    base, att = best_config(va[i], vb[j])
    draw_configuration(ax0, scenario, PAPER_SWEEP_POSE, base, att,
                       title=f"(a) best: {labels[0]} = {va[i]:.3f}, {labels[1]} = {vb[j]:.3f}")
    masked = np.ma.masked_less(grid, 0)
    im = ax1.pcolormesh(va, vb, masked, cmap="viridis", vmin=0, vmax=max(grid.max(), 1e-3),
                        shading="nearest")
    A, B = np.meshgrid(va, vb)
    no = grid < 0
    ax1.scatter(A[no], B[no], s=4, marker="x", color="tab:red", lw=0.5, label="TF = -1")
    ax1.plot(va[i], vb[j], "w*", ms=12, mec="k")
    fig.colorbar(im, ax=ax1, label="tension factor")
    ax1.set_xlabel(labels[0])
    ax1.set_ylabel(labels[1])
    ax1.legend(loc="upper right", fontsize=8)
    ax1.set_title(f"(b) TF (max {grid.max():.3f}; closure on {np.mean(grid > 0):.0%})",
                  fontsize=9)
    fig.suptitle(title)
    rows = [(float(a), float(b), float(t)) for a, b, t in zip(A.ravel(), B.ravel(), grid.ravel())]
    paths = [save_figure(fig, out / f"{stem}.png"),
             write_csv(out / f"{stem}.csv", [labels[0], labels[1], "tf"], rows)]
    plt.close(fig)
    return paths


def fig6(scenario: Scenario, out: Path, n: int = 61) -> list[Path]:
    """Attachment sweep: A slides along its side (y_cA), B along its side (x_cB)."""
    fr = np.linspace(0.0, 1.0, n)
    grid = attachment_sweep(scenario, fr, fr)
    outline = scenario.payload.outline
    ya = outline[1, 1] + fr * (outline[2, 1] - outline[1, 1])
    xb = outline[2, 0] + fr * (outline[3, 0] - outline[2, 0])

    def best(y, x):
        att = scenario.attachments
        att[0] = np.array([outline[1, 0], y]) - scenario.payload.com
        att[1] = np.array([x, outline[2, 1]]) - scenario.payload.com
        return scenario.mid_base(), att

    return _sweep_figure(scenario, out, "fig6_attachment_sweep",
                         "Fig. 6: effect of cable attachment choice (gantries at mid-stroke)",
                         grid, ya, xb, ("y_cA [m]", "x_cB [m]"), best)


def fig7(scenario: Scenario, out: Path, n: int = 61) -> list[Path]:
    """Base sweep: l1_A and l1_B over their strokes, C and D mid-stroke."""
    lo, hi = scenario.base_bounds
    va = np.linspace(lo[0], hi[0], n)
    vb = np.linspace(lo[1], hi[1], n)
    grid = base_sweep(scenario, va, vb)

    def best(a, b):
        base = scenario.mid_base()
        base[:2] = a, b
        return base, scenario.attachments

    return _sweep_figure(scenario, out, "fig7_base_sweep",
                         "Fig. 7: effect of base repositioning (attachments at the tips)",
                         grid, va, vb, ("l1_A [m]", "l1_B [m]"), best)


FIGURES: dict[str, Callable[..., list[Path]]] = {
    "4": fig4, "5": fig5, "6": fig6, "7": fig7,
}


def teams_figure(names: list[str], out: str | Path, cols: int = 4) -> Path:
    """Each team of ``names`` (built-in, ``random:<seed>`` or a TOML path) drawn with every
    robot mid-range and the payload at the centre, in a grid; returns the PNG written."""
    plt = pyplot()
    rows = -(-len(names) // cols)
    fig, axes = plt.subplots(rows, min(cols, len(names)), figsize=(3 * min(cols, len(names)),
                                                                   3.2 * rows), squeeze=False)
    for ax, name in zip(axes.flat, names):
        s = load_scenario(name)
        draw_configuration(ax, s, np.zeros(3), s.q_mid, title=f"{name}: " + " ".join(
            sorted({r.kind for r in s.robots})))
        ax.set_xticks([])
        ax.set_yticks([])
    for ax in list(axes.flat)[len(names):]:
        ax.axis("off")
    fig.tight_layout()
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    path = save_figure(fig, out, dpi=90)
    plt.close(fig)
    return path


def make_figures(out: str | Path = "results/figures", scenario: str | Scenario = "paper",
                 which: list[str] | None = None, log=print, trajectory="paper",
                 figures: dict[str, Callable[..., list[Path]]] | None = None) -> list[Path]:
    """Write the selected figures (default all) into ``out``; returns the written paths.

    ``figures`` maps figure names to drawing functions ``(scenario, out, **extra)``
    (default :data:`FIGURES`; the command line adds Fig. 8 from :mod:`agents.figure8`).
    ``trajectory`` (Fig. 8): a named trajectory, a ``.npy``/``.csv`` file of poses or an array.
    """
    available = FIGURES if figures is None else figures
    scen = load_scenario(scenario) if not isinstance(scenario, Scenario) else scenario
    out = Path(out)
    names = which or list(available)
    unknown = [w for w in names if w not in available]
    if unknown:
        raise ValueError(f"unknown figure(s) {unknown}; available: {list(available)}")
    paths: list[Path] = []
    for k, name in enumerate(names, 1):
        log(f"[{k}/{len(names)}] figure {name} ...")
        extra = {"trajectory": trajectory} if name == "8" else {}
        if name == "loads" and trajectory != "paper":
            extra = {"trajectory": trajectory}
        paths += available[name](scen, out, **extra)
    for p in paths:
        log(f"  wrote {p}")
    return paths
