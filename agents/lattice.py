"""Dynamic programming over a lattice of team configurations with a box velocity bound.

The lattice has, per gantry axis ``j``, points ``start_j + h_j * k`` inside the stroke, and
a move is allowed when it changes index ``j`` by at most ``r_j = floor(v_max dt / h_j)``:
the velocity bound holds exactly on the lattice. The value recursion

    V_t(s) = TF_t(s) + max_{|s' - s|_j <= r_j} V_{t-1}(s')

needs a maximum over a box of neighbours, which separates into one 1-D running maximum
per axis (``m * n_states * (2r + 1)`` comparisons instead of ``n_states * (2r + 1)^m``).
Only the states reachable from the start at step ``t`` (a box of radius ``t r``) are
evaluated. The TF of each stage comes from one batched call of the model per step.

A mobile base moves anywhere in its speed disc, not only in the box inscribed in it: its
two axes ``(x, y)`` then have one reach, the lattice moves ``(dx, dy)`` with ``dx^2 + dy^2
<= R^2`` (``R = v_max dt / h`` cells, ``discs = {x axis: R}``). The maximum over a disc is
the maximum over its rows: for each ``dy``, a 1-D running maximum along ``x`` of half-width
``floor(sqrt(R^2 - dy^2))``, shifted by ``dy`` along ``y`` (``2 floor(R) + 1`` pairs of
passes, exact).

Back-tracking needs ``V_{t-1}``: every value array is kept when that fits in
``memory_mb``; otherwise one in every ``C`` is kept and the others are recomputed one
segment at a time on the way back (at most one extra forward pass).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numba as nb
import numpy as np
from numpy.typing import NDArray

__all__ = ["LatticeSolution", "cells_per_step", "disc_cells", "neighbour_offsets",
           "refine_in_tube", "refine_repeatedly", "running_box_max", "solve_lattice_dp"]

#: relative slack on a disc's radius (a move of exactly ``v_max dt`` is allowed)
_DISC_TOL = 1e-9


def cells_per_step(vstep: NDArray, spacing: NDArray) -> NDArray[np.int64]:
    """Largest index move per step on a lattice of ``spacing`` that keeps ``|dl1| <= vstep``."""
    return np.floor(np.asarray(vstep) / np.asarray(spacing) + 1e-9).astype(np.int64)


#: below this many elements a running maximum runs on one thread: the threads' start-up
#: costs more than the pass itself, and on a busy machine (training runs beside it) far more
#: (the receding horizon's decision took 470 ms with two threads, 61 ms with one)
PARALLEL_MIN_ELEMENTS = 2_000_000


def _running_max_axis_impl(src, dst, r, shift):
    """``dst[o, i, c] = max_k src[o, k, c]`` over ``|k - i - shift| <= r``, the window
    clipped to the axis (``-inf`` where nothing is left of it)."""
    n_out, n, n_in = src.shape
    for o in nb.prange(n_out):
        for i in range(n):
            a = max(0, i + shift - r)
            b = min(n - 1, i + shift + r)
            if a > b:
                for c in range(n_in):
                    dst[o, i, c] = -np.inf
            elif n_in == 1:  # the last axis: a scalar window per element
                v = src[o, a, 0]
                for k in range(a + 1, b + 1):
                    v = max(v, src[o, k, 0])
                dst[o, i, 0] = v
            else:  # whole contiguous rows at a time: the inner loop vectorises
                for c in range(n_in):
                    dst[o, i, c] = src[o, a, c]
                for k in range(a + 1, b + 1):
                    for c in range(n_in):
                        v = src[o, k, c]
                        if v > dst[o, i, c]:
                            dst[o, i, c] = v


# one body, two compilations (prange is range in the serial one): the same maxima either way
_running_max_axis_parallel = nb.njit(cache=True, parallel=True)(_running_max_axis_impl)
_running_max_axis_serial = nb.njit(cache=True)(_running_max_axis_impl)


def _axis_max(cur: NDArray, j: int, r: int, sh: int) -> NDArray:
    shape = cur.shape
    if sh == 0 and (r == 0 or shape[j] == 1):
        return cur
    outer, inner = int(np.prod(shape[:j])), int(np.prod(shape[j + 1:]))
    out = np.empty_like(cur)
    run = _running_max_axis_parallel if cur.size >= PARALLEL_MIN_ELEMENTS else _running_max_axis_serial
    run(cur.reshape(outer, shape[j], inner), out.reshape(outer, shape[j], inner), int(r), int(sh))
    return out


def disc_cells(R: float) -> list[tuple[int, int]]:
    """``(dy, half-width along x)`` of every row of the lattice disc of radius ``R`` cells."""
    top = int(np.floor(R * (1 + _DISC_TOL)))
    r2 = (R * (1 + _DISC_TOL)) ** 2
    return [(dy, int(np.floor(np.sqrt(max(r2 - dy * dy, 0.0))))) for dy in range(-top, top + 1)]


def running_box_max(V: NDArray, radius: NDArray, shift: NDArray | None = None,
                    discs: dict[int, float] | None = None) -> NDArray:
    """``M(s) = max V(s')`` over ``|s' - s - shift|_j <= radius_j`` (per axis ``j``), the
    box clipped to the array; ``-inf`` where it misses the array. The box is separable, so
    one 1-D pass per axis gives the exact maximum. ``discs`` ``{j: R}``: axes ``j, j + 1``
    (a mobile base's x and y) reach the disc of radius ``R`` cells instead (see the module
    docstring); their ``radius`` entries are then unused."""
    cur = np.ascontiguousarray(V, dtype=float)
    discs = discs or {}
    in_disc = set(discs) | {j + 1 for j in discs}
    for j, r in enumerate(radius):
        if j not in in_disc:
            cur = _axis_max(cur, j, int(r), 0 if shift is None else int(shift[j]))
    for j, R in discs.items():
        sx, sy = (0, 0) if shift is None else (int(shift[j]), int(shift[j + 1]))
        best = None
        for dy, rx in disc_cells(R):
            row = _axis_max(_axis_max(cur, j, rx, sx), j + 1, 0, dy + sy)
            best = row.copy() if best is None else np.maximum(best, row, out=best)
        cur = best
    return cur


def neighbour_offsets(radius: NDArray, discs: dict[int, float] | None = None
                      ) -> NDArray[np.int64]:
    """All index moves within ``radius`` per axis (and within each disc of ``discs``, see
    :func:`running_box_max`), smallest total move first (ties in a maximum then go to the
    smaller move: less motion for the same value)."""
    discs = discs or {}
    radius = np.array(radius, dtype=np.int64)
    for j, R in discs.items():
        radius[j] = radius[j + 1] = int(np.floor(R * (1 + _DISC_TOL)))
    grids = np.meshgrid(*[np.arange(-r, r + 1) for r in radius], indexing="ij")
    off = np.stack([g.ravel() for g in grids], axis=1)
    for j, R in discs.items():
        off = off[off[:, j] ** 2 + off[:, j + 1] ** 2 <= (R * (1 + _DISC_TOL)) ** 2]
    return off[np.argsort(np.abs(off).sum(axis=1), kind="stable")]


@dataclass
class LatticeSolution:
    """Optimal index path ``(n_steps + 1, m)``, its value and how it was computed."""

    path: NDArray[np.int64]
    value: float
    evaluations: int  #: configurations whose TF was computed (recomputation included)
    tf_seconds: float  #: time inside the batched TF calls
    seconds: float


def solve_lattice_dp(stage_tf: Callable[[int, NDArray], NDArray], axes: list[NDArray],
                     start: NDArray, radius: NDArray, n_steps: int,
                     memory_mb: float = 1024.0, discs: dict[int, float] | None = None
                     ) -> LatticeSolution:
    """Maximise ``sum_{t=1..n_steps} stage_tf(t, l1_t)`` over lattice paths from ``start``.

    ``stage_tf(t, bases (N, m))`` returns the TF of candidate positions at stage ``t``;
    ``axes[j]`` are the lattice values of axis ``j``; ``start`` its start indices;
    ``radius`` the largest index move per step per axis; ``discs`` ``{j: R}`` the mobile
    bases whose axes ``j, j + 1`` move in a disc of ``R`` cells (:func:`running_box_max`).
    """
    t_begin = time.perf_counter()
    shape = tuple(len(a) for a in axes)
    m = len(shape)
    start = np.asarray(start, dtype=np.int64)
    radius = np.array(radius, dtype=np.int64)
    for j, R in (discs or {}).items():  # the reach of a disc's axes, for the boxes below
        radius[j] = radius[j + 1] = int(np.floor(R * (1 + _DISC_TOL)))
    n_states = int(np.prod(shape))
    full_bases = None
    counters = {"evals": 0, "tf_s": 0.0}

    def bases_of(box: tuple[slice, ...]) -> NDArray:
        nonlocal full_bases
        if all(sl.start == 0 and sl.stop == n for sl, n in zip(box, shape)):
            if full_bases is None:
                full_bases = _product(axes)
            return full_bases
        return _product([a[sl] for a, sl in zip(axes, box)])

    def step(V_prev: NDArray, t: int) -> NDArray:
        M = running_box_max(V_prev, radius, None, discs)
        box = tuple(slice(max(0, s - t * r), min(n, s + t * r + 1))
                    for s, r, n in zip(start, radius, shape))
        bases = bases_of(box)
        a = time.perf_counter()
        tf = stage_tf(t, bases)
        counters["tf_s"] += time.perf_counter() - a
        counters["evals"] += len(bases)
        if len(bases) == n_states:
            M += tf.reshape(shape)  # M is a fresh array: add in place
            return M
        V = np.full(shape, -np.inf)
        V[box] = M[box] + tf.reshape(M[box].shape)
        return V

    V0 = np.full(shape, -np.inf)
    V0[tuple(start)] = 0.0
    # how many value arrays fit; keep every one of them if all fit
    per_array = n_states * 8 / 2**20
    keep_all = (n_steps + 1) * per_array <= memory_mb
    every = 1 if keep_all else max(1, math.ceil(math.sqrt(n_steps)))
    stored: dict[int, NDArray] = {0: V0}
    V = V0
    for t in range(1, n_steps + 1):
        V = step(V, t)
        if t % every == 0 or t == n_steps:
            stored[t] = V
    best = int(np.argmax(V))
    value = float(V.reshape(-1)[best])
    path = np.empty((n_steps + 1, m), dtype=np.int64)
    path[n_steps] = np.unravel_index(best, shape)
    offsets = neighbour_offsets(radius, discs)
    segment: dict[int, NDArray] = {}

    def values_at(t: int) -> NDArray:
        if t in stored:
            return stored[t]
        if t not in segment:
            segment.clear()
            c = (t // every) * every
            Vc = stored[c]
            for k in range(c + 1, min(c + every, n_steps)):
                Vc = step(Vc, k)
                segment[k] = Vc
        return segment[t]

    for t in range(n_steps, 0, -1):
        Vp = values_at(t - 1)
        cand = path[t] + offsets
        ok = np.all((cand >= 0) & (cand < np.array(shape)), axis=1)
        vals = Vp[tuple(cand[ok].T)]
        path[t - 1] = cand[ok][int(np.argmax(vals))]
    return LatticeSolution(path, value, counters["evals"], counters["tf_s"],
                           time.perf_counter() - t_begin)


@nb.njit(cache=True)
def _product_kernel(values, lengths, out):
    m = lengths.shape[0]
    idx = np.zeros(m, dtype=np.int64)
    for n in range(out.shape[0]):
        for j in range(m):
            out[n, j] = values[j, idx[j]]
        j = m - 1
        while j >= 0:
            idx[j] += 1
            if idx[j] < lengths[j]:
                break
            idx[j] = 0
            j -= 1


def _product(axes: list[NDArray]) -> NDArray[np.float64]:
    """Cartesian product of axis values, C order, as a contiguous ``(N, m)`` array."""
    lengths = np.array([len(a) for a in axes], dtype=np.int64)
    values = np.zeros((len(axes), int(lengths.max())))
    for j, a in enumerate(axes):
        values[j, : len(a)] = a
    out = np.empty((int(np.prod(lengths)), len(axes)))
    _product_kernel(values, lengths, out)
    return out


def refine_in_tube(stage_tf: Callable[[int, NDArray], NDArray], centres: NDArray,
                   spacing: NDArray, radius: NDArray, lo: NDArray, hi: NDArray,
                   half_cells: int = 4, discs: dict[int, float] | None = None
                   ) -> tuple[NDArray[np.float64], float, int]:
    """The best path on a finer lattice within a tube around a coarse one.

    ``centres (n + 1, m)`` is a lattice path (its start first) whose points lie on the
    fine lattice of ``spacing`` (consecutive centres a whole number of cells apart); at
    step ``t`` the states are ``centres[t] + spacing * k`` for ``|k_j| <= half_cells``
    inside the strokes ``[lo, hi]``, and a move changes the fine index by at most
    ``radius`` (and each disc of ``discs``, :func:`running_box_max`). The coarse path is in
    the tube, so the answer is never worse than it.
    Returns ``(positions (n + 1, m), value, evaluations)``.
    """
    n, m = len(centres) - 1, centres.shape[1]
    K = int(half_cells)
    width = 2 * K + 1
    steps = np.rint(np.diff(centres, axis=0) / spacing).astype(np.int64)
    if not np.allclose(steps * spacing, np.diff(centres, axis=0), atol=1e-9):
        raise ValueError("refine_in_tube: centres are not on the fine lattice")
    radius = np.array(radius, dtype=np.int64)
    for j, R in (discs or {}).items():
        radius[j] = radius[j + 1] = int(np.floor(R * (1 + _DISC_TOL)))
    k_axis = np.arange(-K, K + 1)
    offsets = _product([k_axis.astype(float)] * m).astype(np.int64)  # (width^m, m), C order
    shape = (width,) * m
    V = np.full(shape, -np.inf)
    V[(K,) * m] = 0.0
    values = [V]
    evals = 0
    for t in range(1, n + 1):
        # index k at step t is index k + steps[t-1] relative to centre t-1
        M = running_box_max(V, radius, steps[t - 1], discs)
        pos = centres[t] + offsets * spacing
        inside = np.all((pos >= lo - 1e-12) & (pos <= hi + 1e-12), axis=1)
        tf = np.full(len(pos), -np.inf)
        tf[inside] = stage_tf(t, np.clip(pos[inside], lo, hi))
        evals += int(inside.sum())
        V = M + tf.reshape(shape)
        values.append(V)
    k = np.array(np.unravel_index(int(np.argmax(V)), shape)) - K
    value = float(V[tuple(k + K)])
    path_k = np.empty((n + 1, m), dtype=np.int64)
    path_k[n] = k
    by_move = neighbour_offsets(np.full(m, K))  # the tube's offsets, ties: smaller move
    for t in range(n, 0, -1):
        # predecessor k' (relative to centre t-1) with |k' - (k + d)| <= radius
        target = path_k[t] + steps[t - 1]
        d = by_move - target
        ok = np.all(np.abs(d) <= radius, axis=1)
        for j, R in (discs or {}).items():
            ok = ok & (d[:, j] ** 2 + d[:, j + 1] ** 2 <= (R * (1 + _DISC_TOL)) ** 2)
        cand = by_move[ok]
        vals = values[t - 1][tuple((cand + K).T)]
        path_k[t - 1] = cand[int(np.argmax(vals))]
    return np.clip(centres + path_k * spacing, lo, hi), value, evals


def refine_repeatedly(stage_tf: Callable[[int, NDArray], NDArray], path: NDArray,
                      spacing: NDArray, vstep: NDArray, lo: NDArray, hi: NDArray, levels: int,
                      half_cells: int = 4, disc_axes: tuple[int, ...] = ()
                      ) -> tuple[NDArray[np.float64], float | None, int]:
    """:func:`refine_in_tube` ``levels`` times, halving the lattice spacing each time.
    ``disc_axes``: the x axes of the mobile bases that move in their disc of ``vstep``.

    Returns ``(positions, value of the last refinement or None if levels == 0, evaluations)``.
    """
    value, evals = None, 0
    for _ in range(levels):
        spacing = spacing / 2
        discs = {j: float(vstep[j] / spacing[j]) for j in disc_axes}
        path, value, n = refine_in_tube(stage_tf, path, spacing, cells_per_step(vstep, spacing),
                                        lo, hi, half_cells, discs)
        evals += n
    return path, value, evals
