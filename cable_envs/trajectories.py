"""Payload trajectories: ``(T, 3)`` arrays of COM poses ``(x, y, phi)`` at a fixed ``dt``.

Named trajectories (:data:`NAMED`) are fixed curves; :func:`random_smooth` draws a smooth
random one from a seed, inside the arena with bounded speed and turn rate. Any ``(T, 3)``
array a user passes is checked by :func:`validate_trajectory`, and :func:`load_trajectory`
reads ``.npy`` or ``.csv`` files of poses.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numba as nb
import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "NAMED",
    "TEXT_SUFFIXES",
    "is_trajectory_file",
    "load_trajectory",
    "Pace",
    "check_pace",
    "circle",
    "draw_hard",
    "figure_eight",
    "line",
    "random_hard",
    "make_trajectory",
    "paper_fig8",
    "draw_pace",
    "random_smooth",
    "random_smooth_params",
    "resolve_trajectory",
    "validate_trajectory",
    "waypoints",
]

N_HARMONICS = 3
N_PARAMS = 3 + 3 * 3 * N_HARMONICS  # centre (x, y, phi) + per axis (weight, freq, phase)


def line(start: ArrayLike, end: ArrayLike, T: int = 100) -> NDArray[np.float64]:
    """Straight line from pose ``start`` to pose ``end`` (rotation interpolated linearly)."""
    s = np.linspace(0.0, 1.0, _check_T(T))[:, None]
    return (1 - s) * np.asarray(start, dtype=float) + s * np.asarray(end, dtype=float)


def circle(center: ArrayLike = (0.0, 0.0), radius: float = 0.25, T: int = 100,
           turns: float = 1.0, phi: float = 0.0, spin: float = 0.0) -> NDArray[np.float64]:
    """Circle of ``turns`` revolutions; orientation ``phi + spin * angle travelled``."""
    a = np.linspace(0.0, 2 * np.pi * turns, _check_T(T))
    c = np.asarray(center, dtype=float)
    return np.column_stack([c[0] + radius * np.cos(a), c[1] + radius * np.sin(a), phi + spin * a])


def figure_eight(center: ArrayLike = (0.0, 0.0), a: float = 0.3, b: float = 0.2, T: int = 100,
                 phi_amplitude: float = 0.3) -> NDArray[np.float64]:
    """Lissajous figure-eight ``(a sin t, b sin 2t)``; orientation swings by ``phi_amplitude``."""
    t = np.linspace(0.0, 2 * np.pi, _check_T(T))
    c = np.asarray(center, dtype=float)
    return np.column_stack([c[0] + a * np.sin(t), c[1] + b * np.sin(2 * t),
                            phi_amplitude * np.sin(t)])


def waypoints(points: ArrayLike, T: int = 100) -> NDArray[np.float64]:
    """Piecewise-linear path through poses ``points (k, 3)``, evenly spaced by arclength
    (rotation counted as arclength at 0.2 m per radian so pure turns take time too)."""
    P = np.asarray(points, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3 or len(P) < 2 or not np.all(np.isfinite(P)):
        raise ValueError(f"waypoints must be a finite (k >= 2, 3) array of poses, got {P.shape}")
    seg = np.hypot(np.diff(P[:, 0]), np.diff(P[:, 1])) + 0.2 * np.abs(np.diff(P[:, 2]))
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s = np.linspace(0.0, cum[-1], _check_T(T))
    return np.column_stack([np.interp(s, cum, P[:, j]) for j in range(3)])


def paper_fig8(T: int = 100) -> NDArray[np.float64]:
    """The paper's Fig. 8 case: it starts at (-0.1, 0.1, 30 deg), which is outside the
    wrench-closure workspace of the mid-stroke gantries, and sweeps to (0.25, -0.15, -10 deg)
    through (0.1, 0.2, 10 deg)."""
    pts = [[-0.1, 0.1, np.radians(30)], [0.1, 0.2, np.radians(10)],
           [0.25, -0.15, np.radians(-10)]]
    return waypoints(pts, T)


def _check_T(T: int) -> int:
    if isinstance(T, bool) or not isinstance(T, (int, np.integer)) or T < 2:
        raise ValueError(f"a trajectory needs T >= 2 poses (an integer), got {T!r}")
    return int(T)


def random_smooth_params(rng: np.random.Generator) -> NDArray[np.float64]:
    """Draw the ``N_PARAMS`` numbers that define one :func:`random_smooth` trajectory."""
    return rng.random(N_PARAMS)


#: a pace setting: one positive number, or a ``(lo, hi)`` range drawn once per trajectory
Pace = float | tuple[float, float]


def check_pace(value, name: str) -> float | tuple[float, float]:
    """``value`` as a positive float or an ordered ``(lo, hi)`` pair of them; else ValueError."""
    def positive(v) -> bool:
        return isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool) \
            and bool(np.isfinite(v)) and v > 0

    if positive(value):
        return float(value)
    if isinstance(value, (list, tuple)) and len(value) == 2 and all(positive(v) for v in value):
        lo, hi = float(value[0]), float(value[1])
        if lo <= hi:
            return (lo, hi)
    raise ValueError(f"{name} must be a positive number or a [lo, hi] range of them "
                     f"with lo <= hi, got {value!r}")


def draw_pace(rng: np.random.Generator, *settings: Pace) -> tuple[float, ...]:
    """One value per setting; ranges take one shared uniform draw from ``rng``.

    A single draw places every ranged setting at the same fraction of its range, so a
    fast trajectory is fast in translation, rotation and tempo together, as a sped-up
    path would be. Nothing is drawn when no setting is a range, so fixed settings give
    the same trajectories (and leave ``rng`` in the same state) as before ranges existed.
    """
    if not any(isinstance(s, tuple) for s in settings):
        return tuple(float(s) for s in settings)
    u = rng.random()
    return tuple(s[0] + u * (s[1] - s[0]) if isinstance(s, tuple) else float(s) for s in settings)


@nb.njit(cache=True)
def _eval_random(params, T, dt, half_x, half_y, cx, cy, max_speeds, max_turns, tempos, max_rot,
                 out):
    """Sum-of-sinusoids trajectories from ``params (B, N_PARAMS)`` into ``out (B, T, 3)``;
    ``max_speeds``, ``max_turns`` and ``tempos`` are per row.

    Scalar libm calls per element: one trajectory comes out bit-identical whether it is
    computed alone (single env) or in a batch (vector env).
    """
    H = 3
    duration = (T - 1) * dt
    for b in range(params.shape[0]):
        p = params[b]
        max_speed, max_turn, tempo = max_speeds[b], max_turns[b], tempos[b]
        c0 = cx + 0.3 * half_x * (2 * p[0] - 1)
        c1 = cy + 0.3 * half_y * (2 * p[1] - 1)
        c2 = 0.5 * max_rot * (2 * p[2] - 1)
        centre = (c0, c1, c2)
        for axis in range(3):
            base = 3 + axis * 3 * H
            wsum = 0.0
            dsum = 0.0
            for h in range(H):
                w = p[base + h]
                om = 2 * math.pi * tempo * (0.25 + 0.75 * p[base + H + h]) * (h + 1) / duration
                wsum += w
                dsum += w * om
            if axis == 0:
                amp = min(0.5 * (0.7 * half_x - abs(c0 - cx)), max_speed / math.sqrt(2.0) * wsum / dsum)
            elif axis == 1:
                amp = min(0.5 * (0.7 * half_y - abs(c1 - cy)), max_speed / math.sqrt(2.0) * wsum / dsum)
            else:
                amp = min(0.5 * (max_rot - abs(c2)), max_turn * wsum / dsum)
            scale = amp / wsum
            for t in range(T):
                out[b, t, axis] = centre[axis]
            for h in range(H):
                om = 2 * math.pi * tempo * (0.25 + 0.75 * p[base + H + h]) * (h + 1) / duration
                ph = 2 * math.pi * p[base + 2 * H + h]
                a = scale * p[base + h]
                # sin(om t + ph) - sin(ph) by the angle-addition recurrence (two sincos
                # per harmonic instead of one per pose): every trajectory starts at its
                # centre, and the values do not depend on the batch it is computed in
                sd, cd = math.sin(om * dt), math.cos(om * dt)
                sn, cs = math.sin(ph), math.cos(ph)
                s0 = sn
                for t in range(T):
                    out[b, t, axis] += a * (sn - s0)
                    sn, cs = sn * cd + cs * sd, cs * cd - sn * sd


def random_smooth(seed: int | np.random.Generator | None = None, T: int = 100, dt: float = 0.1,
                  arena: tuple[float, float, float, float] = (-1.0, 1.0, -1.0, 1.0),
                  max_speed: Pace = 0.2, max_turn_rate: Pace = 0.5,
                  max_rotation: float = np.pi / 4, tempo: Pace = 1.0) -> NDArray[np.float64]:
    """A random smooth trajectory: three random harmonics per axis.

    Parameters
    ----------
    seed : int or Generator
        Same seed, same trajectory.
    T, dt : int, float
        Number of poses and time step.
    arena : (xmin, xmax, ymin, ymax)
        The COM stays within the middle 70% of it.
    max_speed : float or (lo, hi)
        Bound on the COM speed in m/s (guaranteed by construction: the amplitudes are
        scaled so the sum of amplitude x frequency is within it).
    max_turn_rate, max_rotation : float
        Bounds on ``|phi_dot|`` (rad/s) and ``|phi|`` (rad).
    tempo : float or (lo, hi)
        Multiplies every harmonic's frequency. The amplitudes are bounded by the arena,
        so a higher ``max_speed`` alone stops making paths faster; a higher tempo runs the
        same kind of path through more cycles, up to ``max_speed``.

    A range draws one value per trajectory (:func:`draw_pace`), after the harmonics.
    """
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    params = random_smooth_params(rng)[None]
    speed, turn, tempo_ = draw_pace(rng, check_pace(max_speed, "max_speed"),
                                    check_pace(max_turn_rate, "max_turn_rate"),
                                    check_pace(tempo, "tempo"))
    return random_batch(params, _check_T(T), dt, arena, speed, turn, max_rotation, tempo_)[0]


def random_batch(params: NDArray, T: int, dt: float, arena, max_speed: ArrayLike = 0.2,
                 max_turn_rate: ArrayLike = 0.5, max_rotation: float = np.pi / 4,
                 tempo: ArrayLike = 1.0) -> NDArray:
    """Evaluate :func:`random_smooth` trajectories for parameter rows ``params (B, P)``;
    ``max_speed``, ``max_turn_rate`` and ``tempo`` are scalars or one value per row."""
    xmin, xmax, ymin, ymax = arena
    B = len(params)
    out = np.empty((B, T, 3))

    def per_row(v) -> NDArray:
        return np.ascontiguousarray(np.broadcast_to(np.asarray(v, dtype=float), (B,)))

    _eval_random(np.ascontiguousarray(params, dtype=float), T, float(dt), 0.5 * (xmax - xmin),
                 0.5 * (ymax - ymin), 0.5 * (xmin + xmax), 0.5 * (ymin + ymax), per_row(max_speed),
                 per_row(max_turn_rate), per_row(tempo), float(max_rotation), out)
    return out


def random_hard(seed: int) -> NDArray[np.float64]:
    """A random path of the kind of the named hard ones: even seeds a fast figure-eight
    (like ``fast_eight`` / ``sprint_eight``), odd seeds fast waypoints (like
    ``fast_waypoints``), each with its sizes, turns and length drawn from ``seed``.

    Random smooth paths, even at the top of the pace ranges, keep every method in closure;
    these lose it for a myopic one, so a validation set made of them can rank policies on
    the hard benchmark paths without touching those paths themselves."""
    return draw_hard(np.random.default_rng(seed), eight=seed % 2 == 0)


def draw_hard(rng: np.random.Generator, eight: bool | None = None) -> NDArray[np.float64]:
    """A random path of the hard kind (see :func:`random_hard`) drawn from ``rng``: a fast
    figure-eight if ``eight``, fast waypoints if not, and either (one more draw) if None.

    The paths are sized for the ``paper`` scenario's arena (about +-0.4 m around its centre)."""
    if eight is None:
        eight = bool(rng.random() < 0.5)
    if eight:
        center = rng.uniform(-0.05, 0.05, 2)
        return figure_eight(center, rng.uniform(0.3, 0.38), rng.uniform(0.2, 0.28),
                            int(rng.integers(30, 41)), phi_amplitude=rng.uniform(0.5, 0.7)
                            * rng.choice([-1.0, 1.0]))
    quadrants = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=float)
    order = rng.permutation(4)
    xy = quadrants[order] * rng.uniform(0.25, 0.35, (4, 2))
    phi = rng.uniform(0.25, 0.4, 4) * np.where(np.arange(4) % 2 == 0, 1.0, -1.0)
    return waypoints(np.column_stack([xy, phi * rng.choice([-1.0, 1.0])]),
                     int(rng.integers(35, 46)))


NAMED: dict[str, Callable[[int], NDArray[np.float64]]] = {
    "paper": paper_fig8,
    "line": lambda T=100: line([-0.3, -0.2, 0.0], [0.3, 0.2, np.radians(20)], T),
    "circle": lambda T=100: circle((0.0, 0.0), 0.25, T),
    "figure_eight": lambda T=100: figure_eight((0.0, 0.0), 0.3, 0.2, T),
    "waypoints": lambda T=100: waypoints([[-0.3, -0.3, 0.0], [0.3, -0.2, 0.4], [0.2, 0.3, -0.2],
                                          [-0.3, 0.2, 0.0]], T),
    # hard: the payload circles fast relative to the gantries' maximum velocity
    "fast_circle": lambda T=40: circle((0.0, 0.0), 0.3, T, turns=1.0, spin=0.25),
    "fast_eight": lambda T=50: figure_eight((0.0, 0.0), 0.35, 0.25, T, phi_amplitude=0.5),
    # hard and feasible at every pose, but a one-step-ahead method loses closure on it
    "sprint_eight": lambda T=35: figure_eight((0.0, 0.0), 0.35, 0.25, T, phi_amplitude=0.6),
    "fast_waypoints": lambda T=40: waypoints([[-0.35, -0.3, 0.3], [0.35, -0.25, -0.3],
                                              [0.3, 0.35, 0.4], [-0.35, 0.3, -0.3]], T),
}
#: named trajectories with a pose that no gantry configuration holds in wrench closure
#: (``fast_circle`` spins the payload past the workspace): closure 1.0 is impossible there
INFEASIBLE_SOMEWHERE = ("fast_circle",)


def make_trajectory(name: str, T: int | None = None) -> NDArray[np.float64]:
    """A named trajectory (see :data:`NAMED`, and the spatial ones of
    :data:`cable_envs.spatial_trajectories.SPATIAL_NAMED`), with ``T`` poses if given."""
    from .spatial_trajectories import SPATIAL_NAMED

    table = NAMED if name in NAMED else SPATIAL_NAMED
    if name not in table:
        raise ValueError(f"unknown trajectory {name!r}; named ones: {sorted(NAMED)}, spatial: "
                         f"{sorted(SPATIAL_NAMED)}")
    return table[name]() if T is None else table[name](T)


def validate_trajectory(poses: ArrayLike, arena: tuple[float, ...] | None = None,
                        what: str = "trajectory") -> NDArray[np.float64]:
    """Check a user trajectory: shape ``(T >= 2, 3)`` (a planar arena's ``(xmin, xmax,
    ymin, ymax)``, or none) or ``(T >= 2, 6)`` (a spatial arena's six numbers; seven
    columns are a position and a unit quaternion ``(x, y, z, w)``, turned into rotation
    vectors), finite, COM inside the arena."""
    try:
        p = np.array(poses, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{what} must be a numeric (T, 3) array of poses: {exc}") from None
    spatial = arena is not None and len(arena) == 6
    if spatial:
        if p.ndim == 2 and p.shape[1] == 7 and len(p) >= 2:
            from .model.rotations import rotvecs_from_quaternions

            bad = ~np.isfinite(p[:, :3])
            if bad.any():
                t, j = np.argwhere(bad)[0]
                raise ValueError(f"{what} has a non-finite value at pose {t}, column {'xyz'[j]}")
            p = np.column_stack([p[:, :3], rotvecs_from_quaternions(
                p[:, 3:], f"{what}: the quaternion of pose")])
        if p.ndim != 2 or p.shape[1] != 6 or len(p) < 2:
            raise ValueError(f"{what} must have shape (T >= 2, 6) = poses (x, y, z, r_x, r_y, "
                             f"r_z) for a spatial scenario (or (T, 7) with unit quaternions), "
                             f"got {p.shape}")
    elif p.ndim != 2 or p.shape[1] != 3 or len(p) < 2:
        hint = " (a spatial path for a planar scenario?)" if p.ndim == 2 and p.shape[1] in (6, 7) \
            else ""
        raise ValueError(f"{what} must have shape (T >= 2, 3) = poses (x, y, phi), got "
                         f"{p.shape}{hint}")
    bad = ~np.isfinite(p)
    if bad.any():
        t, j = np.argwhere(bad)[0]
        names = ("x", "y", "z", "r_x", "r_y", "r_z") if spatial else ("x", "y", "phi")
        raise ValueError(f"{what} has a non-finite value at pose {t}, column {names[j]}")
    if arena is not None:
        lo, hi = np.asarray(arena, dtype=float)[0::2], np.asarray(arena, dtype=float)[1::2]
        k = len(lo)
        out = np.any((p[:, :k] < lo) | (p[:, :k] > hi), axis=1)
        if out.any():
            t = int(np.argmax(out))
            box = ", ".join(f"{'xyz'[c]} in [{lo[c]:g}, {hi[c]:g}]" for c in range(k))
            at = ", ".join(f"{v:.4g}" for v in p[t, :k])
            raise ValueError(f"{what} leaves the arena {box} at pose {t}: ({at})")
    return p


def is_trajectory_file(value) -> bool:
    """Whether a trajectory option names a file: a ``Path``, a string with a file suffix
    (``.npy`` or a text table) or the path of an existing file."""
    if isinstance(value, Path):
        return True
    return isinstance(value, str) and (value.lower().endswith((".npy", *TEXT_SUFFIXES))
                                       or Path(value).is_file())


def resolve_trajectory(value, arena=None) -> NDArray[np.float64]:
    """A trajectory option: a named trajectory, a file of poses, or poses."""
    if is_trajectory_file(value):
        return load_trajectory(value, arena)
    if isinstance(value, str):
        return validate_trajectory(make_trajectory(value), arena)
    return validate_trajectory(value, arena)


#: text formats a trajectory file may have (columns x, y, phi); ``.npy`` is numpy's binary
TEXT_SUFFIXES = (".csv", ".txt", ".tsv", ".dat")
_DELIMITERS = (",", ";", "\t")


def _parse_text_poses(text: str, path: Path) -> NDArray[np.float64]:
    """Rows of numbers from a text table: any line ending, a delimiter of ``, ; tab`` or
    white space, ``#`` comment lines (numpy.savetxt's header) and one header line of
    names skipped. A row that is not numbers is an error naming its line."""
    lines = [(i + 1, ln.strip()) for i, ln in enumerate(text.lstrip("\ufeff").splitlines())]
    lines = [(i, ln) for i, ln in lines if ln and not ln.startswith("#")]
    if not lines:
        raise ValueError(f"trajectory file {path} holds no poses")
    sample = lines[-1][1]
    delim = next((d for d in _DELIMITERS if d in sample), None)

    def parse(ln: str) -> list[float] | None:
        cells = ln.split(delim) if delim else ln.split()
        try:
            return [float(c) for c in (c.strip() for c in cells) if c != ""]
        except ValueError:
            return None

    rows = []
    for k, (i, ln) in enumerate(lines):
        vals = parse(ln)
        if vals is None:
            if k == 0:  # a header of column names
                continue
            raise ValueError(f"trajectory file {path}: line {i} is not numbers: {ln[:60]!r}")
        rows.append(vals)
    widths = {len(r) for r in rows}
    if len(widths) != 1:
        raise ValueError(f"trajectory file {path}: rows have {sorted(widths)} values; every "
                         "row must hold x, y, phi")
    return np.array(rows, dtype=float)


def load_trajectory(path: str | Path, arena=None) -> NDArray[np.float64]:
    """Read poses from a ``.npy`` file or a text table (``.csv``, ``.txt``, ``.tsv``,
    ``.dat``: columns x, y, phi, as ``numpy.savetxt`` writes them in any format, with or
    without a header) and validate them."""
    path = Path(path)
    if not path.exists():
        raise ValueError(f"trajectory file {path} does not exist")
    if path.is_dir():
        raise ValueError(f"trajectory file {path} is a folder")
    suffix = path.suffix.lower()
    if suffix == ".npy":
        try:
            data = np.load(path, allow_pickle=False)
        except (OSError, ValueError, EOFError) as exc:
            raise ValueError(f"trajectory file {path} is not a numpy .npy array of poses "
                             f"(corrupt, or another format): {type(exc).__name__}") from None
        if not isinstance(data, np.ndarray):
            raise ValueError(f"trajectory file {path} holds several arrays; save one (T, 3) "
                             "array with numpy.save")
    elif suffix in TEXT_SUFFIXES:
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise ValueError(f"trajectory file {path} is not a text table of poses: "
                             f"{type(exc).__name__}") from None
        data = _parse_text_poses(text, path)
    else:
        raise ValueError(f"trajectory file {path}: use .npy or a text table "
                         f"{list(TEXT_SUFFIXES)}, got {path.suffix!r}")
    return validate_trajectory(data, arena, what=f"trajectory file {path}")
