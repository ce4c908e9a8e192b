"""Robot kinds, one file each, found by their ``kind`` name in :data:`ROBOT_KINDS`.

Importing this package registers the built-in kinds; a user's kind registers itself with
:func:`register_robot_kind` (docs/design.md, "Adding a robot kind").
"""

from .arm import RevoluteArm
from .base import ROBOT_KINDS, Robot, WinchForm, register_robot_kind
from .fixed import FixedWinch
from .gantry import Gantry
from .mobile import MobileBase, convex_ccw

__all__ = ["ROBOT_KINDS", "FixedWinch", "Gantry", "MobileBase", "RevoluteArm", "Robot",
           "WinchForm", "convex_ccw", "register_robot_kind"]
