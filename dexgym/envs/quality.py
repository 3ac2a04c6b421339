"""Grasp quality in every step's ``info``: force closure, Ferrari-Canny epsilon, friction margin.

Computed from the fingertip contacts the contact sensors report (the hard-finger contacts of
the seeds), about the object's centre of mass, with the object's friction coefficient:

* ``friction_margin`` (N): smallest ``mu f_n - |f_t|`` over the fingertip contacts, from the
  solver's forces -- every step, exactly;
* ``force_closure`` (bool): seed 002's test (rank G = 6 and an internal force strictly inside
  the 8-sided pyramids); recomputed when the set of touching fingertips changes or a contact
  moves more than ``move_tol_m`` or turns more than ``turn_tol_rad`` since the last computation,
  else the last result is kept;
* ``epsilon``: Ferrari-Canny epsilon of the primitive wrenches of ``epsilon_edges``-sided pyramids
  (default 4; moments divided by the object's bounding radius), by
  :class:`~dexgym.grasp.monitor.EpsilonTracker` -- a cached hull with a rigorous error bound
  ``epsilon_error_bound`` (the exact value lies in [epsilon - bound, epsilon]; the hull is
  recomputed when the bound exceeds 0.02 or 30 % of epsilon). Where the force-closure test fails,
  epsilon is 0 without a hull: the 4 edges are a subset of the test's 8 (same phase), so the origin
  is then outside the 4-edge hull too.

Why 4 edges for epsilon: the 6-D hull of 5 contacts x 8 edges has ~2000 facets and costs ~3 ms in
qhull -- more than the 20 physics steps of an env step -- while 5 x 4 edges give ~380 facets at
~0.5 ms, recomputed only when the cache's bound is exceeded. ``grasp_epsilon(G, mu, n_edges=8)``
(:mod:`dexgym.grasp.quality`) gives the 8-edge value off-line.

Cost (see ``benchmarks/env_throughput.py``, rows with quality on/off): tens of microseconds a step
in a settled grasp, up to ~0.5 ms on steps whose contacts change; on only with ``quality_info=True``.
"""

from __future__ import annotations

import numpy as np

from dexgym.grasp.closure import force_closure
from dexgym.grasp.matrices import grasp_matrix
from dexgym.grasp.monitor import EpsilonTracker
from dexgym.grasp.quality import primitive_wrenches
from dexgym.scene import TIP_CONTACT_SLOTS, TIP_CONTACT_WIDTH, Scene


class QualityInfo:
    """Per-step grasp quality of a scene (see the module docstring)."""

    def __init__(
        self, scene: Scene, mu: float, torque_scale_m: float, n_edges: int = 8, epsilon_edges: int = 4
    ) -> None:
        if n_edges % epsilon_edges:
            raise ValueError(f"epsilon_edges={epsilon_edges} must divide n_edges={n_edges} (a subset of its edges)")
        self.scene, self.mu, self.length, self.n_edges = scene, float(mu), float(torque_scale_m), n_edges
        self.epsilon_edges = int(epsilon_edges)
        self.move_tol_m, self.turn_tol_rad = 1e-3, np.deg2rad(2.0)
        self.tracker = EpsilonTracker(abs_tol=0.02, rel_tol=0.3)
        self.reset()

    def reset(self) -> None:
        self.tracker.reset()
        self._key: tuple | None = None
        self._points = np.zeros((0, 3))
        self._normals = np.zeros((0, 3))
        self._closure = False

    def __call__(self, sensordata: np.ndarray, object_com: np.ndarray) -> dict[str, float | bool]:
        sc = self.scene
        n_f = sc.n_fingers
        slots = sensordata[sc.sensor_tip_contact].reshape(n_f * TIP_CONTACT_SLOTS, TIP_CONTACT_WIDTH)
        found = slots[:, 0] > 0
        # only slots that hold a contact (slot s of a finger is used when found > s)
        slot_index = np.tile(np.arange(TIP_CONTACT_SLOTS), n_f)
        used = found & (slots[:, 0] > slot_index) & (slots[:, 1] > 0)
        if not used.any():
            self._key = None
            return {"force_closure": False, "epsilon": 0.0, "epsilon_error_bound": 0.0, "friction_margin": 0.0}
        s = slots[used]
        fn, ft = s[:, 1], np.hypot(s[:, 2], s[:, 3])
        margin = float(np.min(self.mu * fn - ft))
        points, normals, t1 = s[:, 4:7], s[:, 7:10], s[:, 10:13]
        frames = np.stack([normals, t1, np.cross(normals, t1)], axis=1)
        g_mat = grasp_matrix(points, frames, object_com)
        key = tuple(np.nonzero(used)[0].tolist())
        if (
            key != self._key
            or np.max(np.linalg.norm(points - self._points, axis=1)) > self.move_tol_m
            or np.min(np.sum(normals * self._normals, axis=1)) < np.cos(self.turn_tol_rad)
        ):
            self._closure = bool(force_closure(g_mat, self.mu, self.n_edges).force_closure) if len(s) >= 2 else False
            self._key, self._points, self._normals = key, points.copy(), normals.copy()
        if len(s) >= 2 and self._closure:
            eps, bound = self.tracker(primitive_wrenches(g_mat, self.mu, self.epsilon_edges, self.length), key)
        else:
            eps, bound = 0.0, 0.0
        return {
            "force_closure": self._closure,
            "epsilon": float(eps),
            "epsilon_error_bound": float(bound),
            "friction_margin": margin,
        }
