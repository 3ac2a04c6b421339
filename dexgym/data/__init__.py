"""Demonstration datasets in LeRobot v3 format: recording, replay, tactile point sets.

This subpackage needs the learning extra (``pip install -e ".[learn]"``: lerobot, torch);
``import dexgym`` does not import it.
"""

from dexgym.data.features import lerobot_features, state_keys, state_names
from dexgym.data.recorder import RecordEpisodes, read_metadata
from dexgym.data.replay import ReplayReport, replay
from dexgym.data.tactile import tactile_point_sets

__all__ = [
    "RecordEpisodes",
    "ReplayReport",
    "lerobot_features",
    "read_metadata",
    "replay",
    "state_keys",
    "state_names",
    "tactile_point_sets",
]
