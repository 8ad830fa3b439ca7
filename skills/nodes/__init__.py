"""The registered BT nodes of the assembly: importing this package registers them with trees.engine.

Perceive, ChoosePlacement, ExactPlacement, PlanGrasp, RegraspIfSingular, Place, Verify, Recover,
CalibrateHandEye, WaitForCommand, and the conditions AssemblyComplete, PieceUncertain, PieceInGripper,
HasPlacement, OperatorStopped. Each is thin over pure functions (skills.nodes.geometry, .sequence,
skills.recovery, skills.motion) and talks to hardware only through the `cell` entry's driver interfaces.
"""

from skills.nodes import choose, conditions, perceive, place, recover  # noqa: F401  (registration)
from skills.nodes.cell import Cell, MotionSettings, PieceObservation, PieceObserver, View

__all__ = ["Cell", "MotionSettings", "PieceObservation", "PieceObserver", "View"]
