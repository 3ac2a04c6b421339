"""The independent contact regions of seed 003's grasp synthesis (eq. 9.18) and the deviated contacts in them.

:class:`SynthesisRegions` is the mixin of :class:`~dexgym.grasp.synthesis.GraspSynthesis` that grows the regions
of a stage's grasp over the sampled surface (:mod:`dexgym.grasp.icr`), finds the disc each region holds near its
contact, and checks condition (*) at the deviated points. It reads ``options``, ``obj``, ``mu``,
``torque_scale_m``, ``geometry``, ``n_f``, :meth:`~dexgym.grasp.synthesis.GraspSynthesis.q_vertices_object` and
the surface cache ``_surfaces`` of :class:`~dexgym.grasp.synthesis.GraspSynthesis`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dexgym.grasp.icr import ICRResult, independent_contact_regions, largest_inscribed_disc
from dexgym.grasp.surface import sample_surface
from dexgym.grasp.synthesis_results import StageResult


class SynthesisRegions:
    """Mixin of :class:`~dexgym.grasp.synthesis.GraspSynthesis`: the regions of a grasp and their deviation discs."""

    def regions(self, stage: StageResult, search_fraction: float) -> ICRResult:
        """The ICR (task polytope Q, ``rho = search_fraction s*``) of a stage's grasp over the sampled surface."""
        surf = self._surface(self.options.surface_spacing_m)
        return independent_contact_regions(
            surf,
            stage.contacts_obj,
            stage.normals_in_obj,
            stage.tangents_obj,
            self.mu,
            np.zeros(3),
            self.options.n_edges,
            self.torque_scale_m,
            task_vertices=self.q_vertices_object(stage.object_yaw_rad),
            search_fraction=search_fraction,
        )

    def _surface(self, spacing: float) -> Any:
        if spacing not in self._surfaces:
            self._surfaces[spacing] = sample_surface(self.obj, spacing)
        return self._surfaces[spacing]

    def region_discs(self, icr: ICRResult) -> list[tuple[np.ndarray, float]]:
        """Per contact, the largest disc its region holds within ``disc_search_m`` of the contact: (centre, radius)."""
        surf = self._surface(self.options.surface_spacing_m)
        return [
            largest_inscribed_disc(surf, r, b, icr.points[i], self.options.disc_search_m)
            for i, (r, b) in enumerate(zip(icr.regions, icr.boundaries, strict=True))
        ]

    def guaranteed_deviation(self, icr: ICRResult) -> float:
        """The largest deviation (m) every region of ``icr`` holds a disc of near its contact, 0 without regions."""
        if not icr.force_closure or not icr.regions:
            return 0.0
        radii = [r for _, r in self.region_discs(icr)]
        return max(0.0, float(min(radii)) - 0.5 * self.options.surface_spacing_m)

    def _deviated(
        self, icr: ICRResult, stage: StageResult, i: int, deviation_m: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Contact i of a stage and its deviated points (object frame), with their inward normals."""
        opt = self.options
        c, n = stage.contacts_obj[i], stage.normals_in_obj[i]
        t_a = icr.tangents[i] - (icr.tangents[i] @ n) * n
        t_a /= np.linalg.norm(t_a)
        t_b = np.cross(n, t_a)
        angles = 2 * np.pi * np.arange(opt.n_deviated) / max(opt.n_deviated, 1)
        pts = np.array(
            [c] + [self.geometry.project(c + deviation_m * (np.cos(a) * t_a + np.sin(a) * t_b), i) for a in angles]
        )
        return pts, np.array([-self.geometry.normal(p, i) for p in pts])

    def _deviated_slacks(self, icr: ICRResult, stage: StageResult, deviation_m: float) -> list[np.ndarray]:
        return [icr.row_slacks(i, *self._deviated(icr, stage, i, deviation_m)) for i in range(self.n_f)]

    def deviated_margin(self, icr: ICRResult, stage: StageResult, deviation_m: float) -> float:
        """Smallest slack of condition (*) over the stage's contacts and their deviated points (>= 0: inside)."""
        return float(min(s_.min(initial=np.inf) for s_ in self._deviated_slacks(icr, stage, deviation_m)))
