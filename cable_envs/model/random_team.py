"""Random planar teams from a seed: ``load_scenario("random:<seed>")`` and
``load_scenario("random_arms:<seed>")``.

A team-agnostic policy (issue 27.3) trains on many teams and is judged on teams it never
saw; this module draws them. Every draw is a pure function of its family and seed, built
through the scenario-file reader (:func:`~cable_envs.model.scenario_file.scenario_from_dict`),
so a drawn team is checked exactly as a TOML file is, and :func:`random_team_table` gives the
table to save as one.

Two families (:data:`RANDOM_FAMILIES`) share everything but the kinds drawn: ``random``
(gantries, mobile bases and fixed winches: what the shipped ``any_team_bc`` trained on,
unchanged since) and ``random_arms`` (revolute arms too, from its own stream: seed ``k`` of
one family is not seed ``k`` of the other).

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
kinds           ``random``: gantry 0.45, mobile base 0.35, fixed winch 0.2;
                ``random_arms``: gantry 0.35, mobile base 0.25, arm 0.25, fixed winch
                0.15; in both >= 2 movable robots (a team with fewer is drawn again)
gantry          a rail along its edge, centred on its point, stroke ``U(0.6, 1.4)`` m cut
                to the edge
mobile base     a strip inside its edge, ``U(0.15, 0.3)`` m deep and ``U(0.4, 1.2)`` m
                long, centred on its point and cut to the edge
fixed winch     at its point
arm             pivoting at its point (moved along the edge to at least a link length
                from a corner), link ``U(0.35, 0.6)`` m, its world angle within
                ``U(60, 85)`` degrees either side of the inward normal: the tip (the
                winch) sweeps an arc inside the frame, mid-range pointing at the centre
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
robots (teams of many fixed winches rarely hold every pose). ``random`` draws no arms (the
built-in ``arms`` team is unseen by kind to a policy trained on it); ``random_arms`` does:
over its seeds 0-199 about a quarter of the kept teams' robots are arms
(``tests/test_any_team.py`` checks the shares).
"""

from __future__ import annotations

import copy
import functools
import math
from typing import Any

import numpy as np

__all__ = ["RANDOM_FAMILIES", "RANDOM_PREFIX", "RANDOM_TEAM_KINDS", "is_random_team",
           "random_team", "random_team_family", "random_team_table", "random_team_seed",
           "random_team_toml"]

#: the scenario name prefix of a drawn team of the first family: ``"random:17"``
RANDOM_PREFIX = "random:"
#: each family of drawn teams (its name is the scenario name's prefix, ``"<family>:<seed>"``)
#: and the kinds it draws with their probabilities
RANDOM_FAMILIES = {"random": {"gantry": 0.45, "mobile": 0.35, "fixed": 0.2},
                   "random_arms": {"gantry": 0.35, "mobile": 0.25, "arm": 0.25, "fixed": 0.15}}
#: the kinds ``random:<seed>`` draws and their probabilities
RANDOM_TEAM_KINDS = RANDOM_FAMILIES["random"]
#: each family's stream: ``random``'s is what it always was, so its teams stay bit for bit
_STREAM = {"random": (27,), "random_arms": (27, 1)}
_TEAM_SIZES, _SIZE_P = (4, 5, 6), (0.3, 0.4, 0.3)
_MIN_TF = 0.05
_MAX_TRIES = 2000
#: the poses a kept team must be able to hold (at some configuration), and the share
_PROBE_POSES = np.array([(x, y, p) for x in (-0.3, 0.0, 0.3) for y in (-0.3, 0.0, 0.3)
                         for p in (-0.5, 0.0, 0.5)])
_PROBE_CONFIGS, _MIN_HELD = 64, 0.85


def random_team_family(name: Any) -> str | None:
    """The family ``name`` draws from (``"random:17"``: ``"random"``), or None if it names
    no drawn team."""
    if isinstance(name, str):
        head, sep, _ = name.partition(":")
        if sep and head in RANDOM_FAMILIES:
            return head
    return None


def is_random_team(name: Any) -> bool:
    """Whether ``name`` names a drawn team (``"random:<seed>"``, ``"random_arms:<seed>"``)."""
    return random_team_family(name) is not None


def random_team_seed(name: str) -> int:
    """The seed of ``"<family>:<seed>"`` (a ValueError naming the form otherwise)."""
    family = random_team_family(name)
    text = name.partition(":")[2] if family else None
    if text is None or not text.isdigit():
        forms = " or ".join(f"'{f}:<seed>'" for f in RANDOM_FAMILIES)
        raise ValueError(f"scenario {name!r}: a drawn team is named {forms} with a seed >= 0, "
                         "e.g. 'random:17'")
    return int(text)


def _family(family: str) -> str:
    if family not in RANDOM_FAMILIES:
        raise ValueError(f"random team: unknown family {family!r}; the families are "
                         f"{sorted(RANDOM_FAMILIES)}")
    return family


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
    elif kind == "arm":
        length = rng.uniform(0.35, 0.6)
        pivot = point.copy()
        # a link's length from a corner, so that the tip's arc stays inside the frame
        pivot[along] = float(np.clip(pivot[along], -1.0 + length, 1.0 - length))
        across = 1 - along
        inward = [0.0, 0.0]
        inward[across] = -math.copysign(1.0, point[across])
        mid = math.degrees(math.atan2(inward[1], inward[0]))
        half = rng.uniform(60.0, 85.0)
        r.update(pivot=[round(float(pivot[0]), 4), round(float(pivot[1]), 4)],
                 length=round(float(length), 4),
                 angle_range_deg=[round(mid - half, 4), round(mid + half, 4)])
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


def _draw(rng: np.random.Generator, seed: int, family: str = "random") -> dict:
    ang = 2 * np.pi * np.arange(6) / 6 + rng.uniform(-0.3, 0.3, 6)
    rad = rng.uniform(0.12, 0.25, 6)
    outline = np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])
    com = outline.mean(axis=0) + rng.uniform(-0.02, 0.02, 2)
    m = int(rng.choice(_TEAM_SIZES, p=_SIZE_P))
    p_kind = RANDOM_FAMILIES[family]
    while True:
        kinds = rng.choice(list(p_kind), size=m, p=list(p_kind.values()))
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
    return {"name": f"{family}{seed}",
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


def random_team_table(seed: int, family: str = "random") -> dict:
    """The scenario table of drawn team ``seed`` of ``family`` (what a TOML file of it would
    hold)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"random team: the seed must be an integer >= 0, got {seed!r}")
    return copy.deepcopy(_table(int(seed), _family(family)))


@functools.lru_cache(maxsize=1024)
def _table(seed: int, family: str) -> dict:
    """The drawing itself (about 0.2 s: most draws are redrawn), kept per seed."""
    import warnings

    from .scenario_file import ScenarioError, ScenarioWarning, scenario_from_dict

    rng = np.random.default_rng([seed, *_STREAM[family]])
    for _ in range(_MAX_TRIES):
        table = _draw(rng, int(seed), family)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ScenarioWarning)
                s = scenario_from_dict(table, f"{family}:{seed}")
        except ScenarioError:
            continue
        if s.tension_factor(np.zeros(3), s.q_mid)[0] >= _MIN_TF and _held(s, rng) >= _MIN_HELD:
            return table
    raise RuntimeError(f"random team {family}:{seed}: no acceptable team in {_MAX_TRIES} draws")


def random_team(seed: int, family: str = "random"):
    """Drawn team ``seed`` of ``family`` as a :class:`~cable_envs.model.scenario.Scenario`
    (see the module for the distribution)."""
    import warnings

    from .scenario_file import ScenarioWarning, scenario_from_dict

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ScenarioWarning)
        return scenario_from_dict(random_team_table(seed, family), f"{family}:{seed}")


def random_team_toml(seed: int, family: str = "random") -> str:
    """Drawn team ``seed`` of ``family`` as the text of a scenario TOML file (to read, edit
    or keep)."""
    t = random_team_table(seed, family)

    def val(v: Any) -> str:
        if isinstance(v, str):
            return f'"{v}"'
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {val(x)}" for k, x in v.items()) + " }"
        if isinstance(v, list):
            return "[" + ", ".join(val(x) for x in v) + "]"
        return repr(float(v)) if isinstance(v, float) else repr(int(v))

    lines = [f"# drawn team {family}:{seed} (cable_envs.model.random_team)",
             f"name = {val(t['name'])}", "", "[arena]",
             *(f"{k} = {val(v)}" for k, v in t["arena"].items()), "", "[payload]",
             *(f"{k} = {val(v)}" for k, v in t["payload"].items())]
    for r in t["robots"]:
        lines += ["", "[[robots]]", *(f"{k} = {val(v)}" for k, v in r.items())]
    return "\n".join(lines) + "\n"
