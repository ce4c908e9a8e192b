"""Wrench closure and the tension factor, batched over any leading shape.

``P`` is a pulling map ``(..., n, m)``: ``n`` wrench coordinates (3 planar, 6 spatial),
``m`` cables. Wrench closure means ``rank P = n`` and some ``f > 0`` with ``P f = 0``.
The tension factor (paper eq. 14) is the largest ``min(f) / max(f)`` over those ``f``,
and ``-1`` where there is no wrench closure (the paper's convention).

Methods of :func:`tension_factor`:

``"exact"`` (default)
    The exact max-min value: the closed form ``min|h| / max|h|`` when ``m = n + 1``,
    otherwise the LP ``max t s.t. P f = 0, t <= f_i <= 1`` solved by the compiled
    simplex in :mod:`cable_envs.model.kernels`.
``"simplex"``
    The same LP by the compiled simplex even when ``m = n + 1`` (a second algorithm).
``"highs"``
    The same LP by HiGHS through one reused ``highspy`` model (a third, independent
    solver; slower).
``"paper"``
    The paper's LP (15), ``minimize sum f s.t. P f = 0, f_i >= 1``, by HiGHS; its
    ``min f / max f`` equals the exact value when ``m = n + 1`` and is only a lower
    bound when ``m > n + 1``.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import kernels
from .validation import as_finite_array

__all__ = [
    "TF_METHODS",
    "Closure",
    "classify_closure",
    "tension_distribution",
    "tension_factor",
    "wrench_closure",
]

TF_METHODS = ("exact", "simplex", "highs", "paper")


class Closure(IntEnum):
    """Classification of a configuration."""

    OPEN = kernels.OPEN  #: full rank, but no strictly positive tension balances it
    CLOSED = kernels.CLOSED  #: wrench closure
    DEGENERATE = kernels.DEGENERATE  #: rank loss, zero-length or zero cable


def _as_maps(P: ArrayLike) -> tuple[NDArray[np.float64], tuple[int, ...]]:
    P = as_finite_array(P, "pulling map P")
    if P.ndim < 2:
        raise ValueError(f"pulling map P must have shape (..., n, m), got {P.shape}")
    n, m = P.shape[-2:]
    if n < 1 or m < 1:
        raise ValueError(f"pulling map P has an empty dimension: shape {P.shape}")
    return np.ascontiguousarray(P.reshape(-1, n, m)), P.shape[:-2]


def _evaluate(P: ArrayLike, method: str) -> tuple[NDArray, NDArray, NDArray, tuple[int, ...]]:
    if method not in TF_METHODS:
        raise ValueError(f"unknown tension-factor method {method!r}; choose one of {TF_METHODS}")
    flat, lead = _as_maps(P)
    b, n, m = flat.shape
    tf = np.empty(b)
    status = np.empty(b, dtype=np.int8)
    f = np.zeros((b, m))
    kernels.closure_of_matrices(flat, method == "simplex", tf, status, f)
    if method in ("highs", "paper"):
        from .lp import highs_maxmin, paper_lp

        solve = highs_maxmin if method == "highs" else paper_lp
        for k in np.flatnonzero(status != Closure.DEGENERATE):
            tf[k], f[k] = solve(flat[k])
            status[k] = Closure.CLOSED if tf[k] > 0 else Closure.OPEN
    return tf, status, f, lead


def tension_factor(
    P: ArrayLike, method: str = "exact", return_tensions: bool = False
) -> NDArray[np.float64] | tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Tension factor of each pulling map, ``-1`` where there is no wrench closure.

    Parameters
    ----------
    P : array_like, shape (..., n, m)
        Pulling maps.
    method : {"exact", "simplex", "highs", "paper"}
        See the module docstring. ``"exact"`` is the true max-min value.
    return_tensions : bool
        Also return the tension distribution ``f (..., m)`` that attains it, scaled to
        ``max f = 1`` (all zeros where there is no closure).

    Returns
    -------
    tf : ndarray, shape (...)
        Float64 TF in ``(0, 1]``, or ``-1``.
    """
    tf, _, f, lead = _evaluate(P, method)
    tf = tf.reshape(lead)
    if return_tensions:
        return tf, f.reshape(*lead, f.shape[-1])
    return tf


def classify_closure(P: ArrayLike) -> NDArray[np.int8]:
    """:class:`Closure` code of each pulling map ``(..., n, m)`` as an int8 array."""
    _, status, _, lead = _evaluate(P, "exact")
    return status.reshape(lead)


def wrench_closure(P: ArrayLike) -> NDArray[np.bool_]:
    """Whether each pulling map ``(..., n, m)`` is in wrench closure.

    ``m = n + 1`` uses the sign test on ``h_i = (-1)^i det(P without column i)``;
    larger ``m`` the exact LP (closure iff its optimum ``t* > 0``), which is equivalent
    to Lim et al.'s generic test.
    """
    return classify_closure(P) == Closure.CLOSED


def tension_distribution(P: ArrayLike, method: str = "exact") -> NDArray[np.float64]:
    """Tensions ``f (..., m)`` attaining the TF, ``max f = 1``; zeros without closure."""
    return tension_factor(P, method=method, return_tensions=True)[1]
