"""HiGHS formulations of the two tension-factor LPs (reference solvers).

One ``highspy`` model per LP shape is built once and reused: only the coefficients of
``P`` change between solves, which avoids HiGHS's set-up cost on every call.
"""

from __future__ import annotations

import threading

import numpy as np
from numpy.typing import NDArray

__all__ = ["highs_maxmin", "paper_lp"]

_local = threading.local()


def _model(kind: str, n: int, m: int):
    import highspy

    cache = getattr(_local, "models", None)
    if cache is None:
        cache = _local.models = {}
    key = (kind, n, m)
    if key in cache:
        return cache[key]
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("log_to_console", False)
    h.setOptionValue("presolve", "off")
    inf = highspy.kHighsInf
    if kind == "maxmin":
        # variables f_0..f_{m-1} in [0, 1], t free; maximise t
        for _ in range(m):
            h.addVar(0.0, 1.0)
        h.addVar(-inf, inf)
        h.changeColCost(m, -1.0)
        for j in range(m):  # t - f_j <= 0
            h.addRow(-inf, 0.0, 2, np.array([j, m], dtype=np.int32), np.array([-1.0, 1.0]))
    else:
        # paper eq. 15: minimise sum f, f_i >= 1
        for j in range(m):
            h.addVar(1.0, inf)
            h.changeColCost(j, 1.0)
    for _ in range(n):  # P f = 0, coefficients set per solve
        h.addRow(0.0, 0.0, m, np.arange(m, dtype=np.int32), np.ones(m))
    first_p_row = m if kind == "maxmin" else 0
    cache[key] = (h, first_p_row)
    return cache[key]


def _solve(kind: str, P: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
    import highspy

    n, m = P.shape
    h, r0 = _model(kind, n, m)
    scale = np.abs(P).max(axis=1, keepdims=True)
    Ps = P / np.where(scale > 0, scale, 1.0)
    for i in range(n):
        for j in range(m):
            h.changeCoeff(r0 + i, j, float(Ps[i, j]))
    h.run()
    if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
        return -1.0, np.zeros(m)
    f = np.asarray(h.getSolution().col_value[:m], dtype=float)
    if kind == "maxmin" and f.min() <= 1e-9:
        return -1.0, np.zeros(m)
    f = np.clip(f, 0.0, None)
    return float(f.min() / f.max()), f / f.max()


def highs_maxmin(P: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
    """Exact max-min LP ``max t s.t. P f = 0, t <= f <= 1`` by HiGHS: ``(TF, f)``."""
    return _solve("maxmin", P)


def paper_lp(P: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
    """The paper's LP (15) by HiGHS: ``(min f / max f, f / max f)``; -1 if infeasible."""
    return _solve("paper", P)
