"""The protocol's seeds and constants, in one place: every random path a run trains,
validates or is tested on comes from a seed range named here, and the ranges never meet
(``tests/test_heldout.py`` checks it). ``docs/protocol.md`` describes the protocol.
"""

from __future__ import annotations

__all__ = ["DEFAULT_SPATIAL_TRAJECTORIES", "DEFAULT_TRAJECTORIES", "DEMO_SEED_BASE",
           "FAMILY_DEMO_SEED_BASE", "FAMILY_VALIDATION_SEED_BASE",
           "HARD_DEMO_SEED_BASE", "HELDOUT_SEED_BASE", "MAX_DEMOS", "REPORT_ONLY", "SEED_BASES",
           "SLOW_LENGTH", "SLOW_PACE", "TEAM_SEED_RANGES"]

#: the seeds of drawn teams (``random:<seed>``, :mod:`cable_envs.model.random_team`) by use,
#: each ``[start, stop)``: a team-agnostic policy trains on the first range, chooses its
#: checkpoints on the second, and is reported on the third (and on the built-in teams, which
#: no range holds) once
TEAM_SEED_RANGES = {"train": (0, 100_000), "validation": (100_000, 200_000),
                    "heldout": (1_000_000, 2_000_000)}

#: seeds of the random trajectories a spec ``"validation:k"`` / ``"test:k"`` names. Training
#: draws its trajectories from the run's seed stream, never from these.
#: ``"validation_fast:k"`` is drawn at the fast end of the env's pace ranges: random paths
#: of the pace where closure is at stake, so that choosing the best checkpoint does not
#: need the benchmark's hard trajectories.
#: ``"validation_hard:k"`` is :func:`cable_envs.trajectories.random_hard`: random paths of
#: the kind of the benchmark's hard ones (fast figure-eights and waypoints), which do lose
#: closure; the benchmark's own hard paths stay held out.
#: ``"validation_slow:k"`` is a random path of :data:`SLOW_PACE` over :data:`SLOW_LENGTH`
#: poses, whatever the env's pace: as slow as the benchmark's named paths, where TF = 1
#: holds on a wide plateau and precision decides.
#: ``"validation_family:k"`` is a path of the held-out family's kinds (corners, spirals,
#: sweeps, fast; :mod:`training.protocol.heldout`) from the validation seeds: recipes that must hold
#: on that family are chosen on it, never on ``heldout:k``.
SEED_BASES = {"validation": 1_000_000, "validation_fast": 1_500_000,
              "validation_hard": 1_700_000, "validation_slow": 1_800_000,
              "validation_family": 1_900_000, "test": 2_000_000, "heldout": 5_000_000}
#: the held-out family's seeds (``heldout:<k>``, :mod:`training.protocol.heldout`)
HELDOUT_SEED_BASE = SEED_BASES["heldout"]
#: ``validation_family:<k>``: paths of the same four kinds from the validation seed range,
#: for choosing recipes that must hold on the family without looking at it
FAMILY_VALIDATION_SEED_BASE = SEED_BASES["validation_family"]
#: specs a training config's [eval] may not use: the final report's family
REPORT_ONLY = ("heldout", "test")
#: ``validation_slow``'s (max speed m/s, max turn rate rad/s, tempo) and its length
SLOW_PACE, SLOW_LENGTH = (0.15, 0.3, 1.0), 100
#: demonstration trajectories come from seeds DEMO_SEED_BASE + 10_000 * run seed + k,
#: away from the validation and test seeds; the hard ones ([pretrain] hard_demos) from
#: HARD_DEMO_SEED_BASE + 10_000 * run seed + k. k < MAX_DEMOS keeps the streams apart.
DEMO_SEED_BASE = 3_000_000
HARD_DEMO_SEED_BASE = 4_000_000
MAX_DEMOS = 5_000
#: ``[pretrain] family_demos``: paths of the held-out family's kinds (corners, spirals,
#: sweeps, fast) from seeds FAMILY_DEMO_SEED_BASE + 10_000 * run seed + k: the second half
#: of each run seed's block of the hard stream, which uses k < MAX_DEMOS of it
FAMILY_DEMO_SEED_BASE = HARD_DEMO_SEED_BASE + MAX_DEMOS
#: the benchmark's default trajectories (named paths and ``test:<k>`` random ones); the
#: demonstrations keep their distance from them
DEFAULT_TRAJECTORIES = ("paper", "line", "circle", "figure_eight", "waypoints", "test:0",
                        "test:1", "fast_eight", "sprint_eight", "fast_waypoints")
#: the defaults of a spatial scenario (:mod:`cable_envs.spatial_trajectories`)
DEFAULT_SPATIAL_TRAJECTORIES = ("lift", "turn", "helix", "test:0", "test:1", "fast_helix",
                                "fast_zigzag")
