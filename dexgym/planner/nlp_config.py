"""Settings and index layout of the grasp NLP of seed 002 (:class:`dexgym.planner.nlp.GraspNLP`).

* :class:`PlannerWeights` -- the objective's weights (eq. 4.8);
* :class:`NLPOptions` -- the constraint settings (cones, bounds, margins, gravity, extra ipopt options);
* :class:`Layout` -- the index ranges of the blocks of ``x``, ``p`` and ``g``;
* the units the NLP's rows are written in (:data:`MOMENT_SCALE_M`, :data:`POSE_UNITS`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

DEG = np.pi / 180.0
GRAVITY_PALM_DEFAULT = (0.0, -9.81, 0.0)
#: moment scale of the equilibrium rows (m)
MOMENT_SCALE_M = 0.05
#: units of the pose-tracking term of a pose-free NLP (m, rad)
POSE_UNITS = (1e-3, 1e-3, 1e-3, np.pi / 180.0, np.pi / 180.0, np.pi / 180.0)


@dataclass(frozen=True)
class PlannerWeights:
    """Weights of the objective (eq. 4.8).

    Attributes:
        force: w1 (1/N) on ``F = sum f_n``.
        manipulability: w2 on ``M_ref / M(q)``.
        joint_range: w3 on ``Q(q)``.
        force_reg: w_reg (1/N^2) on ``|f|^2``.
    """

    force: float = 1.0
    manipulability: float = 1.0
    joint_range: float = 2.0
    force_reg: float = 0.02

    def __post_init__(self) -> None:
        for key in ("force", "manipulability", "joint_range", "force_reg"):
            value = getattr(self, key)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"PlannerWeights.{key}={value!r} must be a non-negative weight")


@dataclass(frozen=True)
class NLPOptions:
    """Constraint settings of the grasp NLP (see :mod:`dexgym.planner.nlp`'s docstring).

    Attributes:
        mu_safety: the cones use ``mu_safety * mu``.
        min_normal_n / max_force_n: bounds of the normal force and of every force component (N).
        joint_margin_rad: joint bounds are the limits shrunk by this.
        link_clearance_m: clearance of the sampled link points beyond the link radius.
        tip_gap_m: least gap between neighbouring fingertip spheres.
        pad_cone_rad: largest angle between a contact and its pad centre.
        ordering_margin_rad: least splay difference of neighbouring fingers (eq. 4.13 with a margin).
        torque_fraction: fraction of the motor torque limits the planned forces may use.
        gravity_palm: gravity in the palm frame (m/s^2).
        ipopt: extra ipopt options.
    """

    mu_safety: float = 0.8
    min_normal_n: float = 0.3
    max_force_n: float = 15.0
    joint_margin_rad: float = 2.0 * DEG
    link_clearance_m: float = 0.001
    tip_gap_m: float = 0.002
    pad_cone_rad: float = 45.0 * DEG
    ordering_margin_rad: float = 0.0
    torque_fraction: float = 0.8
    gravity_palm: tuple[float, float, float] = GRAVITY_PALM_DEFAULT
    ipopt: dict[str, Any] = field(default_factory=dict)

    def with_margins(self, joint_rad: float, ordering_rad: float, pad_cone_rad: float, gap_m: float) -> NLPOptions:
        """These options with every kinematic inequality tightened: joint bounds ``joint_rad`` inside the limits,
        the ordering by ``ordering_rad``, the pad cone to ``pad_cone_rad``, fingertip gaps and link clearances
        ``gap_m`` wider. A grasp of them can move in every direction before any of the loose ones binds."""
        return dataclasses.replace(
            self,
            joint_margin_rad=joint_rad,
            ordering_margin_rad=ordering_rad,
            pad_cone_rad=pad_cone_rad,
            tip_gap_m=self.tip_gap_m + gap_m,
            link_clearance_m=self.link_clearance_m + gap_m,
        )

    def __post_init__(self) -> None:
        if not 0 < self.mu_safety <= 1:
            raise ValueError(f"NLPOptions.mu_safety={self.mu_safety!r} must be in (0, 1]")
        if not 0 < self.min_normal_n < self.max_force_n:
            raise ValueError(
                f"NLPOptions needs 0 < min_normal_n < max_force_n, got {self.min_normal_n!r}, {self.max_force_n!r}"
            )
        if not 0 < self.torque_fraction <= 1:
            raise ValueError(f"NLPOptions.torque_fraction={self.torque_fraction!r} must be in (0, 1]")


@dataclass
class Layout:
    """Index ranges of the blocks of ``x``, ``p`` and ``g``."""

    n_f: int
    n_a: int
    n_s: int
    x: dict[str, slice] = field(default_factory=dict)
    p: dict[str, slice] = field(default_factory=dict)
    g: dict[str, slice] = field(default_factory=dict)

    @property
    def nx(self) -> int:
        return max(s.stop for s in self.x.values())

    @property
    def np_(self) -> int:
        return max(s.stop for s in self.p.values())


def _blocks(sizes: list[tuple[str, int]]) -> dict[str, slice]:
    out, start = {}, 0
    for name, n in sizes:
        out[name] = slice(start, start + n)
        start += n
    return out
