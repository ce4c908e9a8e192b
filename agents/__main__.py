"""``python -m agents``: the same as ``cable-envs plan``."""

import sys

from cable_envs.cli import main

sys.exit(main(["plan", *sys.argv[1:]]))
