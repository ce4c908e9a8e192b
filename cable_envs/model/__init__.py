"""The physics and analysis layer: numpy, scipy and numba only (never gymnasium)."""

from .closure import (
    TF_METHODS,
    Closure,
    classify_closure,
    tension_distribution,
    tension_factor,
    wrench_closure,
)
from .payload import Attachment, Payload
from .robots import (
    ROBOT_KINDS,
    FixedWinch,
    FixedWinch3D,
    Gantry,
    Gantry3D,
    Mast,
    MobileBase,
    RevoluteArm,
    Robot,
    register_robot_kind,
)
from .scenario import Evaluation, Scenario
from .scenario_file import (
    BUILTIN_SCENARIOS,
    PLANAR_SCENARIOS,
    SPATIAL_SCENARIOS,
    ScenarioError,
    load_scenario,
    scenario_from_dict,
)
from .spatial_payload import SpatialPayload
from .spatial_scenario import SpatialScenario
from .statics import (
    cable_end_frame,
    payload_body_twist,
    pulling_constraint,
    pulling_map_screw,
    team_jacobian,
)

__all__ = [
    "BUILTIN_SCENARIOS",
    "PLANAR_SCENARIOS",
    "SPATIAL_SCENARIOS",
    "SpatialPayload",
    "SpatialScenario",
    "FixedWinch3D",
    "Gantry3D",
    "Mast",
    "ROBOT_KINDS",
    "RevoluteArm",
    "register_robot_kind",
    "TF_METHODS",
    "Robot",
    "Attachment",
    "Closure",
    "Evaluation",
    "FixedWinch",
    "Gantry",
    "MobileBase",
    "Payload",
    "Scenario",
    "ScenarioError",
    "cable_end_frame",
    "classify_closure",
    "load_scenario",
    "payload_body_twist",
    "pulling_constraint",
    "pulling_map_screw",
    "scenario_from_dict",
    "team_jacobian",
    "tension_distribution",
    "tension_factor",
    "wrench_closure",
]
