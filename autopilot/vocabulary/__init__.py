"""The shared vocabulary of vehicle and ground station: parameters, modes, mission encoding, log topics.

Everything both ends of the link must agree on is declared here once (DESIGN.md, "one source of
truth"). The package is split by subject; import from the submodules or from here.
"""

from autopilot.vocabulary.mission import MissionError, MissionItem, MissionLimits, Waypoint
from autopilot.vocabulary.modes import ControllerType, Mode
from autopilot.vocabulary.params import PARAMS, ParamError, ParamSpec, ParamType, defaults, validate

__all__ = [
    "PARAMS",
    "ControllerType",
    "MissionError",
    "MissionItem",
    "MissionLimits",
    "Mode",
    "ParamError",
    "ParamSpec",
    "ParamType",
    "Waypoint",
    "defaults",
    "validate",
]
