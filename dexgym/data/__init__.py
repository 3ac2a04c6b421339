"""Demonstration datasets in LeRobot v3 format: recording, replay, tactile point sets, Minari export.

This subpackage needs the learning extra (``pip install -e ".[learn]"``: lerobot, torch);
``import dexgym`` does not import it. LeRobot's ``lerobot-eval`` loads it as a plugin
(``--env.discover_packages_path=dexgym.data --env.type=dexgym``, :mod:`dexgym.data.lerobot_env`).
"""

from dexgym.data.features import LAYOUT_VERSION, DatasetLayout, lerobot_features, state_keys, state_names
from dexgym.data.minari_export import to_minari
from dexgym.data.recorder import RecordEpisodes, read_metadata, recover
from dexgym.data.replay import ReplayReport, replay
from dexgym.data.tactile import tactile_point_sets, taxel_grid

__all__ = [
    "LAYOUT_VERSION",
    "DatasetLayout",
    "RecordEpisodes",
    "ReplayReport",
    "lerobot_features",
    "read_metadata",
    "recover",
    "replay",
    "state_keys",
    "state_names",
    "tactile_point_sets",
    "taxel_grid",
    "to_minari",
]
