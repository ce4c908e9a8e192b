"""``python -m agents``: the same as ``cable-envs plan``."""

import argparse
import sys

from .cli import add_parser

parser = argparse.ArgumentParser(prog="python -m agents")
add_parser(parser.add_subparsers(dest="command", required=True))
args = parser.parse_args(["plan", *sys.argv[1:]])
sys.exit(args.func(args))
