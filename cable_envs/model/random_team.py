"""Random planar teams from a seed: ``load_scenario("random:<seed>")``.

A team-agnostic policy (issue 27.3) trains on many teams and is judged on teams it never
saw; this module draws them. Every draw is a pure function of its seed, built through the
scenario-file reader (:func:`~cable_envs.model.scenario_file.scenario_from_dict`), so a
drawn team is checked exactly as a TOML file is, and :func:`random_team_table` gives the
table to save as one.

The distribution (every number uniform unless said):

==============  ========================================================================
arena           ``[-1, 1] x [-1, 1]`` m, the built-in planar teams' frame (the same
                random paths fit)
payload         a convex hexagon: vertex ``k`` at angle ``2 pi k / 6 + U(-0.3, 0.3)``,
                radius ``U(0.12, 0.25)`` m; the COM is the vertices' mean moved by up to
                0.02 m per axis
robots          ``m`` in {4, 5, 6} (probabilities 0.3, 0.4, 0.3); around the frame at
                angles ``theta_0 + 2 pi i / m`` plus up to a quarter slot either way,
                ``theta_0 ~ U(0, 2 pi)``, each on the frame's edge where its ray meets it
kinds           gantry 0.45, mobile base 0.35, fixed winch 0.2, with >= 2 movable robots
                (a team with fewer is drawn again)
gantry          a rail along its edge, centred on its point, stroke ``U(0.6, 1.4)`` m cut
                to the edge
mobile base     a strip inside its edge, ``U(0.15, 0.3)`` m deep and ``U(0.4, 1.2)`` m
                long, centred on its point and cut to the edge
fixed winch     at its point
attachments     ``m`` of the hexagon's vertices, chosen at random and given to the robots
                in the same angular order (cables that do not cross at the middle)
accepted        if the team holds the payload at the centre (pose 0) with every robot
                mid-range with TF >= 0.05, and has wrench closure, at one of 64
                configurations (mid-range and 63 drawn uniformly), at >= 85% of the 27
                poses ``x, y in {-0.3, 0, 0.3}`` m, ``phi in {-0.5, 0, 0.5}`` rad (where
                the random paths go; the built-in ``mixed`` team: 89%); otherwise redrawn
                from the same stream (about 2% of draws are kept)
==============  ========================================================================

The kept teams differ from the draws: over seeds 0-199, 4, 5 and 6 robots make 46%, 43%
and 11% of them, and gantries, mobile bases and fixed winches 50%, 40% and 10% of their
robots (teams of many fixed winches rarely hold every pose). Arms are not drawn (a team
with one is unseen by kind as well as by layout).
"""

from __future__ import annotations

import copy
import functools
import math
from typing import Any

import numpy as np

__all__ = ["RANDOM_PREFIX", "RANDOM_TEAM_KINDS", "is_random_team", "random_team",
           "random_team_table", "random_team_seed", "random_team_toml"]

#: the scenario name prefix of a drawn team: ``"random:17"``
RANDOM_PREFIX = "random:"
#: the kinds drawn and their probabilities
RANDOM_TEAM_KINDS = {"gantry": 0.45, "mobile": 0.35, "fixed": 0.2}
_TEAM_SIZES, _SIZE_P = (4, 5, 6), (0.3, 0.4, 0.3)
_MIN_TF = 0.05
_MAX_TRIES = 2000
#: the poses a kept team must be able to hold (at some configuration), and the share
_PROBE_POSES = np.array([(x, y, p) for x in (-0.3, 0.0, 0.3) for y in (-0.3, 0.0, 0.3)
                         for p in (-0.5, 0.0, 0.5)])
_PROBE_CONFIGS, _MIN_HELD = 64, 0.85


def is_random_team(name: Any) -> bool:
    """Whether ``name`` names a drawn team (``"random:<seed>"``)."""
    return isinstance(name, str) and name.startswith(RANDOM_PREFIX)


def random_team_seed(name: str) -> int:
    """The seed of ``"random:<seed>"`` (a ValueError naming the form otherwise)."""
    text = name[len(RANDOM_PREFIX):] if is_random_team(name) else None
    if text is None or not text.isdigit():
        raise ValueError(f"scenario {name!r}: a drawn team is named 'random:<seed>' with a "
                         "seed >= 0, e.g. 'random:17'")
    return int(text)


def _edge_point(theta: float) -> tuple[np.ndarray, np.ndarray]:
    """Where the ray from the centre at ``theta`` meets the frame's square, and the edge's
    direction there (counter-clockwise)."""
    c, s = math.cos(theta), math.sin(theta)
    if abs(c) >= abs(s):  # a vertical edge, x = +-1
        x = math.copysign(1.0, c)
        return np.array([x, s / abs(c)]), np.array([0.0, x])
    y = math.copysign(1.0, s)
    return np.array([c / abs(s), y]), np.array([-y, 0.0])


def _span(centre: float, length: float) -> tuple[float, float]:
    """``centre +- length / 2`` cut to the edge ``[-1, 1]``."""
    return float(max(-1.0, centre - length / 2)), float(min(1.0, centre + length / 2))


def _robot(kind: str, name: str, point: np.ndarray, tangent: np.ndarray, vertex: int,
           rng: np.random.Generator) -> dict:
    along = 0 if tangent[0] != 0 else 1  # the coordinate that runs along the edge
    r: dict[str, Any] = {"name": name, "kind": kind, "attachment": {"vertex": vertex}}
    if kind == "fixed":
        r["position"] = [round(float(point[0]), 4), round(float(point[1]), 4)]
    elif kind == "gantry":
        lo, hi = _span(point[along], rng.uniform(0.6, 1.4))
        start = point.copy()
        forward = tangent[along] > 0
        start[along] = lo if forward else hi
        r.update(start=[round(float(start[0]), 4), round(float(start[1]), 4)],
                 angle_deg=round(math.degrees(math.atan2(tangent[1], tangent[0])), 4),
                 stroke=round(hi - lo, 4))
    else:  # a mobile base's strip inside its edge
        lo, hi = _span(point[along], rng.uniform(0.4, 1.2))
        depth = rng.uniform(0.15, 0.3)
        across = 1 - along
        edge = point[across]
        inner = edge - math.copysign(depth, edge)
        ranges = [None, None]
        ranges[along] = [round(lo, 4), round(hi, 4)]
        edge = float(edge)
        ranges[across] = sorted([round(float(edge), 4), round(float(inner), 4)])
        r.update(x_range=ranges[0], y_range=ranges[1])
    return r


def _draw(rng: np.random.Generator, seed: int) -> dict:
    ang = 2 * np.pi * np.arange(6) / 6 + rng.uniform(-0.3, 0.3, 6)
    rad = rng.uniform(0.12, 0.25, 6)
    outline = np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])
    com = outline.mean(axis=0) + rng.uniform(-0.02, 0.02, 2)
    m = int(rng.choice(_TEAM_SIZES, p=_SIZE_P))
    while True:
        kinds = rng.choice(list(RANDOM_TEAM_KINDS), size=m, p=list(RANDOM_TEAM_KINDS.values()))
        if sum(k != "fixed" for k in kinds) >= 2:
            break
    theta0 = rng.uniform(0, 2 * np.pi)
    slot = 2 * np.pi / m
    thetas = theta0 + slot * np.arange(m) + rng.uniform(-0.25, 0.25, m) * slot
    # m vertices, handed out in the robots' angular order, starting where the angles agree
    verts = np.sort(rng.choice(6, size=m, replace=False))
    v_ang = np.arctan2(outline[verts, 1] - com[1], outline[verts, 0] - com[0])
    cost = [np.sum(1 - np.cos(thetas - np.roll(v_ang, -s))) for s in range(m)]
    verts = np.roll(verts, -int(np.argmin(cost)))
    robots = []
    for i in range(m):
        point, tangent = _edge_point(float(thetas[i]))
        robots.append(_robot(str(kinds[i]), "ABCDEF"[i], point, tangent, int(verts[i]), rng))
    return {"name": f"random{seed}",
            "arena": {"x": [-1.0, 1.0], "y": [-1.0, 1.0]},
            "payload": {"outline": [[round(float(x), 4), round(float(y), 4)] for x, y in outline],
                        "com": [round(float(com[0]), 4), round(float(com[1]), 4)]},
            "robots": robots}


def _held(s, rng: np.random.Generator) -> float:
    """The share of :data:`_PROBE_POSES` that one of the probe configurations holds."""
    lo, hi = s.q_bounds
    q = np.vstack([s.q_mid, lo + (hi - lo) * rng.random((_PROBE_CONFIGS - 1, len(lo)))])
    n = len(q)
    tf = s.tension_factor(np.repeat(_PROBE_POSES, n, axis=0), np.tile(q, (len(_PROBE_POSES), 1)))
    return float(np.mean(tf.reshape(len(_PROBE_POSES), n).max(axis=1) > 0))


def random_team_table(seed: int) -> dict:
    """The scenario table of drawn team ``seed`` (what a TOML file of it would hold)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"random team: the seed must be an integer >= 0, got {seed!r}")
    return copy.deepcopy(_table(int(seed)))


@functools.lru_cache(maxsize=1024)
def _table(seed: int) -> dict:
    """The drawing itself (about 0.2 s: most draws are redrawn), kept per seed."""
    import warnings

    from .scenario_file import ScenarioError, ScenarioWarning, scenario_from_dict

    rng = np.random.default_rng([seed, 27])
    for _ in range(_MAX_TRIES):
        table = _draw(rng, int(seed))
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ScenarioWarning)
                s = scenario_from_dict(table, f"{RANDOM_PREFIX}{seed}")
        except ScenarioError:
            continue
        if s.tension_factor(np.zeros(3), s.q_mid)[0] >= _MIN_TF and _held(s, rng) >= _MIN_HELD:
            return table
    raise RuntimeError(f"random team {seed}: no acceptable team in {_MAX_TRIES} draws")


def random_team(seed: int):
    """Drawn team ``seed`` as a :class:`~cable_envs.model.scenario.Scenario` (see the module
    for the distribution)."""
    import warnings

    from .scenario_file import ScenarioWarning, scenario_from_dict

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ScenarioWarning)
        return scenario_from_dict(random_team_table(seed), f"{RANDOM_PREFIX}{seed}")


def random_team_toml(seed: int) -> str:
    """Drawn team ``seed`` as the text of a scenario TOML file (to read, edit or keep)."""
    t = random_team_table(seed)

    def val(v: Any) -> str:
        if isinstance(v, str):
            return f'"{v}"'
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {val(x)}" for k, x in v.items()) + " }"
        if isinstance(v, list):
            return "[" + ", ".join(val(x) for x in v) + "]"
        return repr(float(v)) if isinstance(v, float) else repr(int(v))

    lines = [f"# drawn team {RANDOM_PREFIX}{seed} (cable_envs.model.random_team)",
             f"name = {val(t['name'])}", "", "[arena]",
             *(f"{k} = {val(v)}" for k, v in t["arena"].items()), "", "[payload]",
             *(f"{k} = {val(v)}" for k, v in t["payload"].items())]
    for r in t["robots"]:
        lines += ["", "[[robots]]", *(f"{k} = {val(v)}" for k, v in r.items())]
    return "\n".join(lines) + "\n"
