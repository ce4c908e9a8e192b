"""The observation's named parts, one registry: each part's size, element names, bounds
and (for a user's part) how it is computed. :class:`cable_envs.envs.core.TransportCore`
lays out its feature columns from it, in registry order; ``obs_include`` picks the parts.

=========  ==================================================================
``pose``   the payload's pose ``(x, y, phi)``
``path``   the next ``horizon`` poses relative to the current one
``q``      the team's configuration, each coordinate scaled to [-1, 1] (names
           ``<variable>_<robot>``: ``l1_A``, ``x_B``, ``theta_E``)
``cables`` every cable's world angle, then its length
``tf``     the TF of the current configuration (-1 outside closure)
``probe``  optional: the TF landscape at the next pose around ``q``
``ahead``  optional: the TF of staying put ``ahead_steps`` poses on
``wrench_ahead`` optional: the wrench the next ``horizon`` poses require (loads)
=========  ==================================================================

The five default parts and the two optional ones are computed by the compiled kernels of
:mod:`cable_envs.envs.parts`. A user's part is a function of the core after the step::

    def speed(core):                           # (N, 1): the payload's speed, m/s
        k, nxt = core.k, np.minimum(core.k + 1, core.t_len - 1)
        i = np.arange(core.N)
        d = core.traj[i, nxt, :2] - core.traj[i, k, :2]
        return np.hypot(d[:, 0], d[:, 1])[:, None] / core.config.dt

    register_observation_part("speed", 1, speed, low=0.0, high=10.0, doc="payload speed")
    env = gym.make("cable_envs/CableTransport-v0", obs_include=[*OBS_PARTS, "speed"])

``"gantries"``, the name of ``q`` before teams of any kind, still works for one version
with a :class:`DeprecationWarning`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["DEPRECATED_PARTS", "OBSERVATION_PARTS", "OBS_PARTS", "OPTIONAL_OBS_PARTS",
           "ObservationPart", "PROBE_RADII", "register_observation_part",
           "unregister_observation_part"]

#: the probe's radii, as fractions of one step's maximum motion ``v_max * dt``
PROBE_RADII = (1.0, 0.25)


@dataclass(frozen=True)
class ObservationPart:
    """One named part: ``size(core)`` columns named ``names(core)`` within
    ``bounds(core) = (low, high)``; ``compute(core) -> (N, size)`` for a user's part (None:
    a compiled kernel of the env core writes it). ``default``: in the default observation."""

    name: str
    size: Callable[[Any], int]
    names: Callable[[Any], list[str]]
    bounds: Callable[[Any], tuple[list[float], list[float]]]
    compute: Callable[[Any], NDArray[np.float64]] | None = None
    default: bool = False
    doc: str = ""


OBSERVATION_PARTS: dict[str, ObservationPart] = {}
#: old part names and what they are now
DEPRECATED_PARTS = {"gantries": "q"}


def _add(part: ObservationPart) -> None:
    if part.name in OBSERVATION_PARTS or part.name in DEPRECATED_PARTS:
        raise ValueError(f"observation part {part.name!r} exists already; parts: "
                         f"{list(OBSERVATION_PARTS)}")
    OBSERVATION_PARTS[part.name] = part


# ------------------------------------------------------------ the built-in parts
def _arena(core):
    xmin, xmax, ymin, ymax = core.scenario.arena[:4]
    return xmin, xmax, ymin, ymax


def _max_cable(core) -> float:
    """An upper bound of every cable's length: the span of every place a winch can be
    (each kind's reach, and the ends of its bounds) and the arena, plus the payload."""
    s = core.scenario
    xmin, xmax, ymin, ymax = _arena(core)
    a = np.asarray(s.arena, dtype=float)
    pts = [s.winch_positions_unchecked(core.lo), s.winch_positions_unchecked(core.hi),
           [a[0::2], a[1::2]]]
    pts += [r.reach() for r in s.robots]
    span = np.ptp(np.vstack(pts), axis=0)
    return float(np.linalg.norm(span) + np.abs(core.attach).max() * 2)


#: a spatial pose's names: the COM and the rotation vector
SPATIAL_POSE = ("x", "y", "z", "rx", "ry", "rz")


def _pose_bounds(core):
    if core.spatial:  # rotation vectors have norm <= pi (scipy's, and the paths')
        a = core.scenario.arena
        return [a[0], a[2], a[4], -np.pi, -np.pi, -np.pi], [a[1], a[3], a[5], np.pi, np.pi, np.pi]
    xmin, xmax, ymin, ymax = _arena(core)
    return [xmin, ymin, -np.pi], [xmax, ymax, np.pi]


def _path_bounds(core):
    if core.spatial:
        a = core.scenario.arena
        w, h, z = a[1] - a[0], a[3] - a[2], a[5] - a[4]
        return [-w, -h, -z, -2 * np.pi, -2 * np.pi, -2 * np.pi] * core.K, [
            w, h, z, 2 * np.pi, 2 * np.pi, 2 * np.pi] * core.K
    xmin, xmax, ymin, ymax = _arena(core)
    w, h = xmax - xmin, ymax - ymin
    return [-w, -h, -np.pi] * core.K, [w, h, np.pi] * core.K


def _path_names(core) -> list[str]:
    elems = [f"d{e}" for e in SPATIAL_POSE] if core.spatial else ["dx", "dy", "dphi"]
    return [f"path{h}_{e}" for h in range(1, core.K + 1) for e in elems]


def _cable_names(core) -> list[str]:
    names = core.scenario.robot_names
    if core.spatial:  # a unit direction has no wrap-around (an azimuth has)
        return ([f"cable_u{e}_{a}" for a in names for e in "xyz"]
                + [f"cable_length_{a}" for a in names])
    return [f"cable_angle_{a}" for a in names] + [f"cable_length_{a}" for a in names]


def _cable_bounds(core):
    m, top = core.m, _max_cable(core)
    if core.spatial:
        return [-1.0] * 3 * m + [0.0] * m, [1.0] * 3 * m + [top] * m
    return [-np.pi] * m + [0.0] * m, [np.pi] * m + [top] * m


def _coordinate_names(core) -> list[str]:
    return [f"{v}_{a.name}" for a in core.scenario.robots for v in a.variables]


def _probe_names(core) -> list[str]:
    coords = _coordinate_names(core)
    names = ["probe_tf_next"]
    for r in PROBE_RADII:
        names += [f"probe_d{s}{r:g}_{c.removeprefix('l1_')}" for c in coords for s in ("+", "-")]
    return names


_add(ObservationPart("pose", lambda c: c.pose_dim,
                     lambda c: list(SPATIAL_POSE) if c.spatial else ["x", "y", "phi"],
                     _pose_bounds, default=True,
                     doc="the payload's pose (x, y, phi; in space x, y, z and the rotation vector)"))
_add(ObservationPart("path", lambda c: c.pose_dim * c.K, _path_names, _path_bounds, default=True,
                     doc="the next horizon poses relative to the current one"))
_add(ObservationPart("q", lambda c: c.d, _coordinate_names,
                     lambda c: ([-1.0] * c.d, [1.0] * c.d), default=True,
                     doc="the team's configuration scaled to [-1, 1]"))
_add(ObservationPart("cables", lambda c: (4 if c.spatial else 2) * c.m, _cable_names,
                     _cable_bounds, default=True,
                     doc="every cable's world angle (in space: unit direction), then its length"))
_add(ObservationPart("tf", lambda c: 1, lambda c: ["tf"], lambda c: ([-1.0], [1.0]),
                     default=True, doc="the TF of the current configuration"))
# the probe costs 1 + 4 d TF evaluations a step: computed only when observed
_add(ObservationPart("probe", lambda c: 1 + 2 * len(PROBE_RADII) * c.d, _probe_names,
                     lambda c: ([-1.0] + [-2.0] * 2 * len(PROBE_RADII) * c.d,
                                [1.0] + [2.0] * 2 * len(PROBE_RADII) * c.d),
                     doc="TF at the next pose, and its change for moves of each coordinate"))
_add(ObservationPart("ahead", lambda c: len(c.ahead_steps),
                     lambda c: [f"ahead_tf{h}" for h in c.ahead_steps],
                     lambda c: ([-1.0] * len(c.ahead_steps), [1.0] * len(c.ahead_steps)),
                     doc="TF of the current configuration ahead_steps poses on"))
def _wrench_ahead(core) -> NDArray[np.float64]:
    """The required wrench at the next ``horizon`` poses (the last past the end), forces
    over the force scale, the moment also over ``l_c``: what the path will ask of the
    cables (zero for a scenario without loads)."""
    K, n = max(core.K, 1), core.wrench_dim
    out = np.empty((core.N, n * K))
    i = np.arange(core.N)
    moment = np.full(n // 2, core.inv_lc) if core.spatial else [core.inv_lc]
    scale = np.r_[np.ones(n - len(moment)), moment] / core.force_scale
    for h in range(1, K + 1):
        kk = np.minimum(core.k + h, core.t_len - 1)
        out[:, n * (h - 1): n * h] = core.wrench[i, kk] * scale
    return out


def _wrench_names(core) -> list[str]:
    elems = ("fx", "fy", "fz", "tx", "ty", "tz") if core.spatial else ("fx", "fy", "tau")
    return [f"wrench{h}_{e}" for h in range(1, max(core.K, 1) + 1) for e in elems]


_add(ObservationPart(
    "wrench_ahead", lambda c: c.wrench_dim * max(c.K, 1), _wrench_names,
    lambda c: ([-10.0] * c.wrench_dim * max(c.K, 1), [10.0] * c.wrench_dim * max(c.K, 1)),
    _wrench_ahead, doc="the required wrench at the next horizon poses, over the force scale"))
_BUILT_IN = frozenset(OBSERVATION_PARTS)
#: the default observation's parts, in order
OBS_PARTS = tuple(n for n, p in OBSERVATION_PARTS.items() if p.default)
#: the built-in parts a user may add to ``obs_include``
OPTIONAL_OBS_PARTS = tuple(n for n, p in OBSERVATION_PARTS.items() if not p.default)


def register_observation_part(name: str, size: int, compute: Callable[[Any], NDArray],
                              low: float = -np.inf, high: float = np.inf, doc: str = "",
                              names: list[str] | None = None) -> None:
    """Add a part that ``obs_include`` may name: ``compute(core) -> (N, size)`` after each
    step and reset, within ``[low, high]`` (an existing name is a ValueError)."""
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"observation part name must be an identifier, got {name!r}")
    if isinstance(size, bool) or not isinstance(size, int) or size < 1:
        raise ValueError(f"observation part {name!r}: size must be an integer >= 1, got {size!r}")
    if not callable(compute):
        raise TypeError(f"observation part {name!r}: compute must be callable, got {compute!r}")
    if names is not None and len(names) != size:
        raise ValueError(f"observation part {name!r}: {len(names)} names for size {size}")
    elem = list(names) if names is not None else [f"{name}{i}" for i in range(size)]
    _add(ObservationPart(name, lambda c: size, lambda c: elem,
                         lambda c: ([float(low)] * size, [float(high)] * size), compute, False, doc))


def unregister_observation_part(name: str) -> None:
    """Remove a part added by :func:`register_observation_part` (the built-in ones stay)."""
    if name in _BUILT_IN:
        raise ValueError(f"observation part {name!r} is built in")
    OBSERVATION_PARTS.pop(name, None)
