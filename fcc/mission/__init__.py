"""Mission plans: items as the mission protocol carries them, their validation, and the sequencer."""

from fcc.mission.items import MissionItem, validate_item, validate_plan
from fcc.mission.sequencer import MissionSequencer

__all__ = ["MissionItem", "MissionSequencer", "validate_item", "validate_plan"]
