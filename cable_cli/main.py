"""``cable-envs``: the sub-commands of every layer under one command.

==============  ===============================================================
``figures``     the paper's Figs. 4-8 (PNG + CSV); ``loads`` for a loaded scenario
``plan``        planners along a trajectory, their metrics
``train``       an SB3 policy from a config file
``benchmark``   the quality benchmark: every method and shipped policy, held-out paths
``compare``     planners and policy files on validation sets
``soup``        average policy files offline
``sweep``       a Ray Tune sweep over config settings x seeds
``speed``       the speed benchmark, a table (``bench`` is its old name)
==============  ===============================================================
"""

from __future__ import annotations

import argparse
import sys

__all__ = ["build_parser", "main"]


def _figures(args: argparse.Namespace) -> int:
    from agents.figure8 import fig8
    from agents.loads_figure import fig_loads
    from cable_envs.figures import FIGURES, make_figures
    from cable_envs.model import load_scenario

    figures = {**FIGURES, "8": fig8}
    if load_scenario(args.scenario).loads.is_loaded or "loads" in (args.only or []):
        figures["loads"] = fig_loads  # a loaded scenario: where it can hold its payload
    make_figures(args.out, args.scenario, args.only, trajectory=args.trajectory,
                 figures=figures)
    return 0


def _speed(args: argparse.Namespace) -> int:
    from .speed import main as speed_main

    return speed_main((["--quick"] if args.quick else []) + (["--only", *args.only] if args.only else []))


def _add_benchmark(sub) -> None:
    """The benchmark's parser with ``--retrain`` (training runs first, then the benchmark
    scores those policies: the top layer composes the two, so neither imports the other)."""
    from training.evaluation.benchmark import add_parser

    p = add_parser(sub)
    p.add_argument("--retrain", action="store_true",
                   help="train the shipped configs first and benchmark those policies")
    p.add_argument("--ship", action="store_true", help="with --retrain: replace the shipped policies")
    bench = p.get_default("func")

    def run(args: argparse.Namespace) -> int:
        if args.ship and not args.retrain:
            raise ValueError("--ship needs --retrain")
        if args.retrain:
            from training.runs.retrain import retrain

            args.policies = retrain(ship=args.ship)
        return bench(args)

    p.set_defaults(func=run)


def _team(args: argparse.Namespace) -> int:
    """``cable-envs team``: print each team's TOML (a drawn team's as drawn), or draw them."""
    from cable_envs.model import load_scenario
    from cable_envs.model.random_team import (
        is_random_team,
        random_team_family,
        random_team_seed,
        random_team_toml,
    )
    from cable_envs.model.scenario_file import BUILTIN_DIR, BUILTIN_SCENARIOS

    if args.png:
        from cable_envs.figures import teams_figure

        print(f"wrote {teams_figure(args.names, args.png)}")
        return 0
    for name in args.names:
        if is_random_team(name):
            print(random_team_toml(random_team_seed(name), random_team_family(name)))
        else:
            load_scenario(name)  # a bad file is named before anything is printed
            path = BUILTIN_DIR / f"{name}.toml" if name in BUILTIN_SCENARIOS else name
            print(open(path, encoding="utf-8").read())
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The ``cable-envs`` parser with every sub-command (SB3 is imported only when a
    training sub-command runs)."""
    from agents.cli import add_parser as add_plan
    from training.evaluation.compare import add_parser as add_compare
    from training.runs.soup import add_parser as add_soup
    from training.runs.train import add_parser as add_train
    from training.sweeps.sweep import add_parser as add_sweep

    from .speed import SECTIONS

    p = argparse.ArgumentParser(prog="cable-envs", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    f = sub.add_parser("figures", help="write the paper's figures (PNG + CSV)")
    f.add_argument("--out", default="results/figures", help="output folder")
    f.add_argument("--scenario", default="paper", help="built-in name or scenario TOML path")
    f.add_argument("--only", nargs="*", help="figure numbers to make (default: all)")
    f.add_argument("--trajectory", default="paper",
                   help="Fig. 8: named trajectory or a .npy/.csv file of poses")
    f.set_defaults(func=_figures)
    b = sub.add_parser("speed", aliases=["bench"], help="the speed benchmark (a table)")
    b.add_argument("--quick", action="store_true", help="smaller problem sizes")
    b.add_argument("--only", nargs="*", choices=list(SECTIONS), help="sections to run")
    b.set_defaults(func=_speed)
    t = sub.add_parser("team", help="a team's scenario file (a drawn team 'random:<seed>' "
                       "or 'random_arms:<seed>' too), or a picture of teams")
    t.add_argument("names", nargs="+",
                   help="built-in names, random:<seed>, random_arms:<seed> or TOML paths")
    t.add_argument("--png", default=None, help="draw the teams into this PNG instead")
    t.set_defaults(func=_team)
    add_plan(sub)
    add_train(sub)
    _add_benchmark(sub)
    add_compare(sub)
    add_soup(sub)
    add_sweep(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    """Run one sub-command; a ValueError is printed as ``cable-envs <cmd>: error: ...``
    (exit 2) instead of a traceback."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ValueError as exc:
        print(f"cable-envs {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
