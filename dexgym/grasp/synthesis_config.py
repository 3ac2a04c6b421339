"""The task and the settings of seed 003's grasp synthesis (:class:`dexgym.grasp.synthesis.GraspSynthesis`).

* :class:`TaskWrenches` -- the wrenches the grasp must apply, and the task polytope Q they span (eq. 9.10);
* :func:`gravity_task` -- the task of holding the object's weight under some gravity directions;
* :class:`SynthesisOptions` -- the settings of both problems (eqs. 9.10-9.14 and 9.15-9.18).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dexgym.objects import ObjectSpec

DEG = np.pi / 180.0


@dataclass(frozen=True)
class TaskWrenches:
    """The task: the wrenches the grasp must apply to the object, in the object frame.

    Attributes:
        wrenches: (k, 6) ``[force (N); moment about the object's centre (N m)]`` the contacts must apply
            (minus the disturbances: for a weight ``m g``, ``-m g``).
        robustness: half-width of the cross-polytope's force directions added to Q (relative to the unit task
            directions), so that Q holds the origin inside and the grasp also resists every other force a little;
        moment_robustness: the same for the moments (scaled by ``1 / L``). Kept small: a grasp on a cylinder's
            lateral surface resists at most ``mu R / L`` of axial moment per newton of normal force whatever its
            contacts, so a large moment share would cap every grasp's Q depth at the same value.
        name: a label.
    """

    wrenches: np.ndarray
    robustness: float = 0.3
    moment_robustness: float = 0.05
    name: str = "task"

    def vertices(self, torque_scale_m: float) -> np.ndarray:
        """(v, 6) vertices of Q in the scaled wrench space ``(f, m / L)``: the unit task directions, then the
        cross-polytope of half-widths ``robustness`` (forces) and ``moment_robustness`` (moments)."""
        w = np.atleast_2d(np.asarray(self.wrenches, dtype=float)).copy()
        w[:, 3:] /= torque_scale_m
        norms = np.linalg.norm(w, axis=1)
        w = w[norms > 1e-12] / norms[norms > 1e-12, None]
        scale = np.r_[np.full(3, self.robustness), np.full(3, self.moment_robustness)]
        cross = scale * np.vstack([np.eye(6), -np.eye(6)])
        return np.vstack([w, cross])


def gravity_task(
    obj: ObjectSpec, gravity_obj: np.ndarray, load_factor: float = 1.0, robustness: float = 0.3, name: str = "hold"
) -> TaskWrenches:
    """Hold the object's weight under each gravity vector ``gravity_obj`` (k, 3) of the object frame (m/s^2).

    A liquid's centre of mass hangs along gravity (``dexgym.objects``), so the weight's moment about the centre
    is zero; only forces enter.
    """
    g = np.atleast_2d(np.asarray(gravity_obj, dtype=float))
    w = np.zeros((len(g), 6))
    w[:, :3] = -load_factor * obj.total_mass_kg * g
    return TaskWrenches(w, robustness=robustness, name=name)


@dataclass(frozen=True)
class SynthesisOptions:
    """Settings of the two synthesis problems.

    Attributes:
        n_edges: friction-pyramid edges (seed 003: 8).
        mu: friction coefficient (None: the object's).
        torque_scale_m: ``L`` dividing the moments (None: the object's smallest half extent).
        joint_margin_rad: joint bounds are the limits shrunk by this (9.11).
        link_clearance_m: clearance of sampled link points beyond the link radius (9.14).
        palm_clearance_m: clearance of the palm's surface points from the object.
        tip_gap_m: least gap between neighbouring fingertip spheres.
        pad_cone_rad: largest angle between a contact and its pad's centre (the pad must feel it).
        object_range_m: the object's centre may move this far (each axis) from its nominal placement.
        yaw_range_rad: the box may turn this far about the vertical (the round objects are symmetric about it).
        deviation_m: the deviated contacts' distance (seed 003: 4 mm); where a region of the task grasp is
            narrower, the largest deviation every region holds (the regions of a slim object can be narrower than
            4 mm: the cone turns with the surface normal).
        surface_spacing_m: spacing of the surface samples the regions are grown over.
        disc_search_m: (9.18) holds each contact in the largest disc of its region within this of the task
            grasp's contact (a local move: the posture must reach it).
        disc_room_m: the narrowest region keeps a disc this wide for its contact to move in (the deviation is
            reduced by it).
        n_deviated: deviated points per contact (seed 003: 4).
        search_fraction: ``rho / s*`` of the ICR (the share of the task grasp's Q depth every grasp drawn from the
            regions keeps).
        joint_range_weight: weight of the joint-range index (seed 002, eq. 4.7) regularising both problems.
        compatibility_weight_floor: directions whose ``u^T J J^T u`` falls below this (m^2) are capped, so the
            compatibility index stays finite at singular postures.
        mean_depth_weight: weight of the mean per-direction depth next to the Q depth in (9.10)
            (:mod:`dexgym.grasp.synthesis`).
        homotopy_mu: where the start has no force closure, the task problem is solved first at this friction
            coefficient, then at the object's.
        max_iter: ipopt iterations of the task problem; robust_max_iter: of each robust solve (an infeasible
            one is stopped there).
        ipopt: extra ipopt options.
    """

    n_edges: int = 8
    mu: float | None = None
    torque_scale_m: float | None = None
    joint_margin_rad: float = 2.0 * DEG
    link_clearance_m: float = 0.001
    palm_clearance_m: float = 0.005
    tip_gap_m: float = 0.002
    pad_cone_rad: float = 45.0 * DEG
    object_range_m: float = 0.02
    yaw_range_rad: float = 30.0 * DEG
    deviation_m: float = 0.004
    surface_spacing_m: float = 0.001
    disc_search_m: float = 0.003
    disc_room_m: float = 0.0005
    n_deviated: int = 4
    search_fraction: float = 0.2
    joint_range_weight: float = 0.02
    compatibility_weight_floor: float = 1e-6
    mean_depth_weight: float = 0.1
    homotopy_mu: float = 1.0
    max_iter: int = 600
    robust_max_iter: int = 300
    ipopt: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.n_edges < 3:
            raise ValueError(f"SynthesisOptions.n_edges={self.n_edges!r} must be at least 3")
        if not (self.deviation_m > 0 and self.surface_spacing_m > 0 and self.n_deviated >= 1):
            raise ValueError(
                f"SynthesisOptions.deviation_m={self.deviation_m!r} and surface_spacing_m={self.surface_spacing_m!r} "
                f"must be positive lengths (m) and n_deviated={self.n_deviated!r} at least 1"
            )
        if not 0 < self.search_fraction <= 1:
            raise ValueError(f"SynthesisOptions.search_fraction={self.search_fraction!r} must lie in (0, 1]")
