"""The options every tactile sensor model of dexgym takes (noise, quantisation, dead taxels, latency, thresholds),
and the error function the pads' skin model integrates with."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from dexgym.arguments import Boolean, Integer, Nullable, Real, Spec, check_kwargs


def erf(x: np.ndarray) -> np.ndarray:
    """Vectorised error function (Abramowitz & Stegun 7.1.26, |error| < 1.5e-7)."""
    x = np.asarray(x, dtype=float)
    s = np.sign(x)
    a = np.abs(x)
    t = 1.0 / (1.0 + 0.3275911 * a)
    y = 1.0 - (
        ((((1.061405429 * t - 1.453152027) * t) + 1.421413741) * t - 0.284496736) * t + 0.254829592
    ) * t * np.exp(-a * a)
    return s * y


# erf tabulated for the hot path: linear interpolation on a 2.5e-3 grid is within 1e-6 of erf,
# and one np.interp call costs less than the dozen array operations of the formula.
_ERF_X = np.linspace(-5.0, 5.0, 4001)
_ERF_Y = erf(_ERF_X)


def erf_fast(x: np.ndarray) -> np.ndarray:
    """erf by table interpolation (|error| < 1e-6), for the per-step tactile computation."""
    return np.interp(x, _ERF_X, _ERF_Y)


@dataclass(frozen=True)
class TactileOptions:
    """Sensor imperfections and thresholds.

    Attributes:
        noise_std_n: standard deviation of additive Gaussian noise per taxel (N).
        bits: quantisation resolution; 0 disables quantisation.
        full_scale_n: reading that maps to the top code (saturation), N per taxel.
        dead_fraction: fraction of taxels that read zero, drawn anew at every reset.
        latency_steps: readings are delayed by this many control steps.
        contact_threshold_n: a fingertip is "in contact" when its pad total exceeds this.
        tangential: read the tangential-force channel (``True``/``False``); ``None`` (default):
            where every pad has ``measures_tangential``.
    """

    noise_std_n: float = 0.0
    bits: int = 0
    full_scale_n: float = 10.0
    dead_fraction: float = 0.0
    latency_steps: int = 0
    contact_threshold_n: float = 0.05
    tangential: bool | None = None

    def __post_init__(self) -> None:
        for key, spec in TACTILE_SCHEMA.items():
            object.__setattr__(self, key, spec.check(f"tactile[{key!r}]", getattr(self, key)))

    @classmethod
    def from_kwargs(cls, options: TactileOptions | Mapping | None) -> TactileOptions:
        """Options from ``None`` (the defaults), a :class:`TactileOptions` or a dict of some of its fields."""
        if options is None:
            return cls()
        if isinstance(options, TactileOptions):
            return options
        return cls(**check_kwargs("tactile", options, TACTILE_SCHEMA))


#: the sensor options and their valid values (see :class:`TactileOptions`)
TACTILE_SCHEMA: dict[str, Spec] = {
    "noise_std_n": Real(0.0, unit="N"),
    "bits": Integer(0, 32),
    "full_scale_n": Real(0.0, low_open=True, unit="N per taxel"),
    "dead_fraction": Real(0.0, 1.0, high_open=True),
    #: delays beyond 1000 control steps (tens of seconds) are refused: no episode is that long
    "latency_steps": Integer(0, 1000, unit="control steps"),
    "contact_threshold_n": Real(0.0, unit="N"),
    "tangential": Nullable(Boolean(), "as the pads say"),
}
