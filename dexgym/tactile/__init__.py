"""Tactile pads: the one reading type and sensor protocol (:mod:`dexgym.tactile.reading`), the sensor options
(:mod:`dexgym.tactile.options`) and the fingertip pads of the five-finger hands (:mod:`dexgym.tactile.fingertip`).

The SDH2-like hand's 68-texel pads, whose geometry is the hand's, are :mod:`dexgym.sdh2.pad`; they follow the same
protocol and return the same reading type.
"""

from dexgym.tactile.fingertip import PadGeometry, TactileSensor
from dexgym.tactile.options import TACTILE_SCHEMA, TactileOptions, erf, erf_fast
from dexgym.tactile.reading import TactileFrame, TactileReading, TactileSensorModel
from dexgym.tactile.slots import _TABLE_STEP

__all__ = [
    "TACTILE_SCHEMA",
    "_TABLE_STEP",
    "PadGeometry",
    "TactileFrame",
    "TactileOptions",
    "TactileReading",
    "TactileSensor",
    "TactileSensorModel",
    "erf",
    "erf_fast",
]
