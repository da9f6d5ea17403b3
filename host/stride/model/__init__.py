"""Robot descriptions: URDF + YAML in, the firmware's compiled model table out."""

from .errors import ModelError
from .spec import RobotDescription, load_robot

__all__ = ["ModelError", "RobotDescription", "load_robot"]
