"""Robot kinds, one file each, found by their ``kind`` name in :data:`ROBOT_KINDS`.

Importing this package registers the built-in kinds; a user's kind registers itself with
:func:`register_robot_kind` (docs/design.md, "Adding a robot kind").
"""

from .arm import RevoluteArm
from .arm3d import Arm3D
from .base import ROBOT_KINDS, Robot, WinchForm, register_robot_kind
from .fixed import FixedWinch
from .fixed3d import FixedWinch3D
from .gantry import Gantry
from .gantry3d import Gantry3D
from .mast import Mast
from .mobile import MobileBase, convex_ccw
from .spatial import SpatialRobot

__all__ = ["ROBOT_KINDS", "Arm3D", "FixedWinch", "FixedWinch3D", "Gantry", "Gantry3D", "Mast",
           "MobileBase", "RevoluteArm", "Robot", "SpatialRobot", "WinchForm", "convex_ccw",
           "register_robot_kind"]
