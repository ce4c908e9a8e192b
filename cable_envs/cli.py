"""``cable-envs`` command line: subcommands for figures, speed benchmarks and more."""

from __future__ import annotations

import argparse
import sys

__all__ = ["main"]


def _figures(args: argparse.Namespace) -> int:
    from .figures import make_figures

    make_figures(args.out, args.scenario, args.only, trajectory=args.trajectory)
    return 0


def _bench(args: argparse.Namespace) -> int:
    from .bench import main as bench_main

    return bench_main(["--quick"] if args.quick else [])


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="cable-envs", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    f = sub.add_parser("figures", help="write the paper's figures (PNG + CSV)")
    f.add_argument("--out", default="results/figures", help="output folder")
    f.add_argument("--scenario", default="paper", help="built-in name or scenario TOML path")
    f.add_argument("--only", nargs="*", help="figure numbers to make (default: all)")
    f.add_argument("--trajectory", default="paper",
                   help="Fig. 8: named trajectory or a .npy/.csv file of poses")
    f.set_defaults(func=_figures)
    b = sub.add_parser("bench", help="speed benchmarks (a table)")
    b.add_argument("--quick", action="store_true", help="smaller problem sizes")
    b.set_defaults(func=_bench)
    from agents.cli import add_parser as add_plan_parser

    add_plan_parser(sub)
    _add_training_parsers(sub)
    return p


def _add_training_parsers(sub) -> None:
    """``train``, ``benchmark``, ``compare`` and ``soup``: their modules import SB3 only when
    they run."""
    from training.benchmark import add_parser as add_benchmark
    from training.compare import add_parser as add_compare
    from training.soup import add_parser as add_soup
    from training.train import add_parser as add_train

    add_train(sub)
    add_benchmark(sub)
    add_compare(sub)
    add_soup(sub)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ValueError as exc:
        print(f"cable-envs {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
