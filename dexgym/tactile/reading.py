"""The one reading type and the one sensor protocol every tactile pad model of dexgym follows.

Two pad models exist: the 4x4 fingertip pads of the five-finger hands (:class:`dexgym.tactile.TactileSensor`,
readings :class:`dexgym.tactile.TactileFrame`) and the 68-texel pads of the two-finger SDH2-like hand
(:class:`dexgym.sdh2.pad.PadSensor`, readings :class:`dexgym.sdh2.pad.PadReading`). Both readings are a
:class:`TactileReading` -- per pad the taxel forces, their total and the contact flag -- plus what that pad model
adds (the five-finger pads a contact centroid on the fingertip sphere, the SDH2 pads the barycentre along the pad,
the active texels and saturation). Both sensors are a :class:`TactileSensorModel`. Every env exposes its current
reading as ``env.unwrapped.tactile_reading``, so a consumer that needs only the common fields (a video's heat maps,
a dataset's tactile feature, a tactile-only policy) works on either family unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from dexgym.tactile.options import TactileOptions


@dataclass
class TactileReading:
    """One step's reading of every pad of a hand (one row per pad, in the hand's finger order).

    Attributes:
        taxels: (n_pads, rows, cols) normal force per taxel (N); cells a pad does not have read 0.
        total_n: (n_pads,) the sum over each pad (N).
        in_contact: (n_pads,) bool, the pad's total above the sensor's ``contact_threshold_n``.
    """

    taxels: np.ndarray
    total_n: np.ndarray
    in_contact: np.ndarray


@dataclass
class TactileFrame(TactileReading):
    """One reading of every fingertip pad: a :class:`~dexgym.tactile.reading.TactileReading` (``taxels``,
    ``total_n``, ``in_contact``; one row per finger) and the contact centroid.

    Attributes:
        centroid_uv: (n_fingers, 2) contact centroid in the chart, eq. 9.19 (m); 0 without contact.
        centroid_tip: (n_fingers, 3) the centroid mapped onto the fingertip surface (fingertip frame, m).
    """

    centroid_uv: np.ndarray
    centroid_tip: np.ndarray


@runtime_checkable
class TactileSensorModel(Protocol):
    """What a pad model offers every consumer: its options and layout, a per-episode reset of its imperfections
    (dead taxels, latency buffer), the summary of a taxel array into its reading, and the layout's metadata for
    datasets."""

    options: TactileOptions
    shape: tuple[int, int, int]  #: (n_pads, rows, cols)

    def reset(self, rng: np.random.Generator) -> None:
        """Draw the episode's imperfections (dead taxels) and empty the latency buffer."""

    def summarise(self, taxels: np.ndarray) -> TactileReading:
        """The reading of a (n_pads, rows, cols) taxel array (N): totals, contact flags and the model's extras."""

    def metadata(self) -> dict:
        """The taxel layout (positions, normals, pitch, ...) for a dataset's metadata."""
