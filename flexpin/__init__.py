"""flexpin: coupled rigid–flexible dynamics of redundant robots on Pinocchio."""

from flexpin.beam import Beam, Section
from flexpin.exceptions import FlexpinError, FlexpinWarning
from flexpin.robot import FlexibleRobot

__version__ = "0.1.0"

__all__ = ["Beam", "FlexibleRobot", "FlexpinError", "FlexpinWarning", "Section", "__version__"]
