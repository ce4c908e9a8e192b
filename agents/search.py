"""Derivative-free maximisation of TF over a box of team configurations.

TF is a ratio of a minimum and a maximum of determinants, and -1 off the workspace: it
is continuous but not smooth inside, flat outside, and gradients (analytic or finite
differences) are useless at the kinks and zero outside. So every search here evaluates
many candidates in one batched call of the model: a lattice over the box, then a compass
(pattern) search around the best point whose step halves when no neighbour improves.
It is deterministic, respects the box exactly, and costs a few dozen batched calls.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

__all__ = ["MAX_LATTICE", "SOBOL_POINTS", "lattice_points", "maximise_in_box", "sobol_points"]

#: the largest lattice a search evaluates (5 per axis on 8 variables, ``mobile``'s)
MAX_LATTICE = 5 ** 8
#: the candidates of a box too large for a lattice: a scrambled Sobol sequence, fixed seed
SOBOL_POINTS = 4096


def lattice_points(lo: NDArray, hi: NDArray, per_axis: int) -> NDArray[np.float64]:
    """``per_axis**m`` evenly spaced points of the box ``[lo, hi]`` (C order)."""
    axes = [np.linspace(a, b, per_axis) for a, b in zip(lo, hi)]
    grids = np.meshgrid(*axes, indexing="ij")
    return np.ascontiguousarray(np.stack([g.ravel() for g in grids], axis=1))


def sobol_points(lo: NDArray, hi: NDArray, n: int, seed: int = 0) -> NDArray[np.float64]:
    """``n`` points of the box ``[lo, hi]`` from a scrambled Sobol sequence (seeded, so a
    search is deterministic), the box's centre in place of the first."""
    from scipy.stats import qmc

    u = qmc.Sobol(len(lo), scramble=True, seed=seed).random(n)  # n a power of 2: balanced
    u[0] = 0.5
    return lo + u * (hi - lo)


def maximise_in_box(f: Callable[[NDArray], NDArray], lo: NDArray, hi: NDArray,
                    x0: NDArray | None = None, per_axis: int = 5, tol: float = 1e-4,
                    max_iter: int = 40) -> tuple[NDArray[np.float64], float, int]:
    """Best ``x`` in ``[lo, hi]`` for the batched objective ``f (N, m) -> (N,)``.

    Returns ``(x, f(x), evaluations)``. ``x0`` (if given) is a candidate too, so the
    answer is never worse than staying put.
    """
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    m = len(lo)
    if per_axis ** m <= MAX_LATTICE:
        cand = lattice_points(lo, hi, per_axis)
    else:  # a full lattice would not fit (16 variables: 5^16 points): a Sobol sample
        cand = sobol_points(lo, hi, SOBOL_POINTS)
    if x0 is not None:
        cand = np.vstack([np.clip(x0, lo, hi)[None], cand])  # first: ties keep x0
    vals = f(cand)
    n_eval = len(cand)
    k = int(np.argmax(vals))
    x, best = cand[k].copy(), float(vals[k])
    if best <= -1.0:
        return x, best, n_eval  # no closure anywhere sampled: nothing to climb
    step = 0.5 * (hi - lo) / max(per_axis - 1, 1)
    dirs = np.vstack([np.eye(m), -np.eye(m)])
    for _ in range(max_iter):
        if step.max() < tol:
            break
        trial = np.clip(x + dirs * step, lo, hi)
        v = f(trial)
        n_eval += len(trial)
        j = int(np.argmax(v))
        if v[j] > best + 1e-12:
            x, best = trial[j], float(v[j])
        else:
            step = 0.5 * step
    return x, best, n_eval
