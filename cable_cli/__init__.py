"""The ``cable-envs`` command line: the top layer, which may import every other.

``cable_cli.main`` dispatches the sub-commands; ``cable_cli.speed`` is the speed benchmark.
"""
