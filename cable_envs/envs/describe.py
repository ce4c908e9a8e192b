"""What a robot knows of itself and its team: the fixed-size description that lets one
policy act for a team it has never seen (issue 27.3; ``transport_v0(describe=True)``).

Each movable robot of a planar team gets :data:`DESCRIPTION_SIZE` numbers, the same for
every team (world frame, metres; constant over an episode):

==================  ===========================================================
``kind_<k>``        one-hot of :data:`DESCRIBED_KINDS` (a kind not listed: zeros,
                    told apart by its geometry alone)
``reach<c>_<end>``  for each of its (up to :data:`MAX_COORDS`) coordinates, where the
                    winch is with that coordinate at its low and its high end and the
                    others mid-range: what each action moves (zeros past its own)
``rate<c>``         each coordinate's rate limit over ``v_max``
``attach_x/y``      its attachment point on the payload (body frame, from the COM)
``team_size``       the number of cables over :data:`MAX_OTHERS` + 1
``other<i>_*``      the next :data:`MAX_OTHERS` robots counter-clockwise (by the angle of
                    their mid-range winch about the arena's centre), fixed ones too:
                    present, movable, mid-range winch x, y, attachment x, y (zeros
                    past the team)
==================  ===========================================================

The dynamic part of a robot's view (its coordinates, cable, the probe of the team's TF
for its own moves) comes from :mod:`cable_envs.multi.transport_v0`'s local observation,
laid out with every robot's coordinates padded to :data:`MAX_COORDS` so that each column
means the same for every kind.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["DESCRIBED_KINDS", "DESCRIPTION_BOUND", "DESCRIPTION_SIZE", "MAX_COORDS", "MAX_OTHERS",
           "description_names", "robot_descriptions"]

#: the movable kinds a description names (one-hot)
DESCRIBED_KINDS = ("gantry", "mobile", "arm")
#: a planar robot's most coordinates (a mobile base's x and y)
MAX_COORDS = 2
#: how many of the other robots a description holds
MAX_OTHERS = 5
#: every description element's bound in the observation space (metres and ratios)
DESCRIPTION_BOUND = 10.0
_OTHER = ("present", "movable", "winch_x", "winch_y", "attach_x", "attach_y")


def description_names() -> list[str]:
    """The :data:`DESCRIPTION_SIZE` element names, in order."""
    names = [f"kind_{k}" for k in DESCRIBED_KINDS]
    names += [f"reach{c}_{end}_{e}" for c in range(MAX_COORDS) for end in ("lo", "hi")
              for e in "xy"]
    names += [f"rate{c}" for c in range(MAX_COORDS)] + ["attach_x", "attach_y", "team_size"]
    names += [f"other{i}_{e}" for i in range(MAX_OTHERS) for e in _OTHER]
    return names


#: the number of numbers in one robot's description
DESCRIPTION_SIZE = len(description_names())


def robot_descriptions(scenario, v_max: float) -> NDArray[np.float32]:
    """Every movable robot's description ``(movable robots, DESCRIPTION_SIZE)``, in the
    team's robot order (see the module). Planar teams only."""
    if getattr(scenario, "pose_dim", 3) != 3:
        raise ValueError(f"team descriptions are planar; scenario {scenario.name!r} is spatial")
    lo, hi = scenario.q_bounds
    mid = scenario.q_mid
    winch_mid = scenario.winch_positions(mid)
    attach = scenario.attachments
    rates = scenario.speed_limits(v_max) / v_max
    centre = np.array([np.mean(scenario.arena[0:2]), np.mean(scenario.arena[2:4])])
    rel = winch_mid - centre
    angle = np.arctan2(rel[:, 1], rel[:, 0])
    m = scenario.num_robots
    slices = scenario.robot_slices
    out = []
    for j, (robot, sl) in enumerate(zip(scenario.robots, slices)):
        if sl.stop == sl.start:
            continue
        row = np.zeros(DESCRIPTION_SIZE)
        if robot.kind in DESCRIBED_KINDS:
            row[DESCRIBED_KINDS.index(robot.kind)] = 1.0
        k = len(DESCRIBED_KINDS)
        for c, i in enumerate(range(sl.start, sl.stop)):
            if c >= MAX_COORDS:
                raise ValueError(f"robot {robot.name!r} has {sl.stop - sl.start} coordinates; "
                                 f"a description holds up to {MAX_COORDS}")
            for e, end in enumerate((lo[i], hi[i])):
                q = mid.copy()
                q[i] = end
                row[k + 4 * c + 2 * e: k + 4 * c + 2 * e + 2] = scenario.winch_positions(q)[j]
            row[k + 4 * MAX_COORDS + c] = rates[i]
        k += 5 * MAX_COORDS
        row[k:k + 2] = attach[j]
        row[k + 2] = m / (MAX_OTHERS + 1)
        k += 3
        # the others, counter-clockwise from this robot
        turn = np.mod(angle - angle[j], 2 * np.pi)
        order = [o for o in np.argsort(turn, kind="stable") if o != j][:MAX_OTHERS]
        for i, o in enumerate(order):
            movable = slices[o].stop > slices[o].start
            row[k + 6 * i: k + 6 * i + 6] = [1.0, float(movable), *winch_mid[o], *attach[o]]
        out.append(row)
    return np.asarray(out, dtype=np.float32).reshape(-1, DESCRIPTION_SIZE)
