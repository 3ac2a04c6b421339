"""Tactile fingertip pads: per-taxel normal force (N), contact centroid and total force.

How the readings are made
-------------------------
A taxel array on each fingertip sphere (default 4x4, the Tekscan array of seed 003). Each
solver contact between a fingertip and the object carries a normal force ``f_n`` (newtons,
from the constraint solver, the value ``mj_contactForce`` reports). A real pad does not see
a point: its elastomer skin spreads the load, so we read each contact as a Gaussian
pressure of width ``skin_sigma_m`` (about a millimetre) centred where the contact lies in
the pad's chart, and integrate it exactly over every taxel's cell (a product of error
functions). Hence

* readings are *spatially distributed*: a fingertip pressed on a flat face lights the taxel
  under the contact and its neighbours, never a single taxel (the known failure of rigid
  point contacts that makes a pad look blind);
* they are *physically consistent*: the taxels of a fingertip sum to its normal contact
  force, less only the Gaussian mass that falls outside the pad (under 1 % for a contact
  more than 2.5 sigma inside the edge); a test holds the sum to ``mj_contactForce`` within 5 %;
* they cost a few microseconds per contact and work on any fingertip geometry.

Why not MuJoCo's native ``tactile`` sensor: it reports penetration depths (m), not forces,
roughly proportional to force only after a per-geometry calibration, and on curved pads
(a plate on a capsule) it reads a large offset whatever the force (measured here, see
``shared/design/MEASURED.md``). ``touch`` sensors give one number per zone. Spreading the
solver's own contact force is exact in total and spatially faithful.

Chart: a taxel's coordinates (u, v) are its geodesic offsets (m) from the pad centre along
the pad's row and column axes (azimuthal-equidistant projection on the fingertip sphere).

Options model a real sensor: Gaussian noise (N), quantisation to ``bits`` over
``full_scale_n`` (with saturation), dead taxels (a fraction, drawn per episode) and a
latency of whole control steps.

Tangential force (``tangential`` option; by default where the pads say so, ``PadSpec.measures_tangential``):
per fingertip the tangential part of the contact force the pad applies to the object, summed over
its contacts, as a vector in the fingertip frame (N) -- the shear sensor of seed 001's fingertip
(section 4.2: one FlexiForce for the normal, one for the tangential component). It takes the
Gaussian noise (per component) and the latency of the taxels.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from dexgym.hands.model import HandModel, PadSpec
from dexgym.tactile.options import TactileOptions, erf, erf_fast
from dexgym.tactile.reading import TactileFrame
from dexgym.tactile.slots import SlotReadout

_SQRT2 = np.sqrt(2.0)


class PadGeometry:
    """Chart and taxel cells of one pad on a fingertip sphere of radius ``radius_m``."""

    def __init__(self, pad: PadSpec, radius_m: float) -> None:
        self.pad = pad
        self.radius_m = float(radius_m)
        self.normal = np.asarray(pad.normal_tip, dtype=float)
        self.e_u = np.asarray(pad.row_axis_tip, dtype=float)
        self.e_v = np.cross(self.normal, self.e_u)
        p = pad.pitch_m
        self.u_edges = (np.arange(pad.rows + 1) - pad.rows / 2.0) * p
        self.v_edges = (np.arange(pad.cols + 1) - pad.cols / 2.0) * p
        self.u_centres = 0.5 * (self.u_edges[1:] + self.u_edges[:-1])
        self.v_centres = 0.5 * (self.v_edges[1:] + self.v_edges[:-1])

    def chart(self, directions_tip: np.ndarray) -> np.ndarray:
        """(n, 2) chart coordinates (u, v) in metres of unit directions in the fingertip frame."""
        d = np.atleast_2d(directions_tip)
        cos_phi = np.clip(d @ self.normal, -1.0, 1.0)
        phi = np.arccos(cos_phi)
        w = np.stack([d @ self.e_u, d @ self.e_v], axis=1)
        rho = np.linalg.norm(w, axis=1)
        scale = np.where(rho > 1e-12, self.radius_m * phi / np.maximum(rho, 1e-12), 0.0)
        return w * scale[:, None]

    def surface_point(self, uv: np.ndarray) -> np.ndarray:
        """(n, 3) points on the fingertip sphere (fingertip frame, m) of chart coordinates."""
        uv = np.atleast_2d(uv)
        rho = np.linalg.norm(uv, axis=1)
        phi = rho / self.radius_m
        safe = np.maximum(rho, 1e-12)
        tang = (uv[:, :1] * self.e_u + uv[:, 1:2] * self.e_v) / safe[:, None]
        d = np.cos(phi)[:, None] * self.normal + np.sin(phi)[:, None] * tang
        return self.radius_m * d

    def taxel_positions(self) -> np.ndarray:
        """(rows, cols, 3) taxel centres on the fingertip surface, fingertip frame (m)."""
        uu, vv = np.meshgrid(self.u_centres, self.v_centres, indexing="ij")
        return self.surface_point(np.stack([uu.ravel(), vv.ravel()], axis=1)).reshape(self.pad.rows, self.pad.cols, 3)

    def taxel_normals(self) -> np.ndarray:
        """(rows, cols, 3) outward unit normals at the taxel centres, fingertip frame."""
        return self.taxel_positions() / self.radius_m

    def spread(self, uv: np.ndarray, force_n: np.ndarray) -> np.ndarray:
        """(n, rows, cols) taxel forces of n point loads at chart points ``uv`` (skin spreading)."""
        s = _SQRT2 * self.pad.skin_sigma_m
        cu = 0.5 * np.diff(erf((self.u_edges[None, :] - uv[:, :1]) / s), axis=1)
        cv = 0.5 * np.diff(erf((self.v_edges[None, :] - uv[:, 1:2]) / s), axis=1)
        return force_n[:, None, None] * cu[:, :, None] * cv[:, None, :]


class TactileSensor(SlotReadout):
    """The pads of a hand (all fingers must share one pad layout)."""

    def __init__(self, hand: HandModel, options: TactileOptions | None = None) -> None:
        pads = [f.pad for f in hand.fingers]
        if any(p is None for p in pads):
            raise ValueError(f"hand {hand.name!r} has fingers without a tactile pad")
        shapes = {(p.rows, p.cols) for p in pads}
        if len(shapes) != 1:
            raise ValueError(f"hand {hand.name!r}: every pad must have the same rows x cols, got {shapes}")
        self.options = options or TactileOptions()
        self.geometries = [PadGeometry(f.pad, f.tip_radius_m) for f in hand.fingers]
        self.n_fingers = len(pads)
        self.shape = (self.n_fingers, pads[0].rows, pads[0].cols)
        self._dead = np.zeros(self.shape, dtype=bool)
        self._history: deque[np.ndarray] = deque(maxlen=self.options.latency_steps + 1)
        self._rng = np.random.default_rng(0)
        layouts = {(p.rows, p.cols, p.pitch_m, p.skin_sigma_m) for p in pads}
        if len(layouts) != 1:
            raise ValueError(f"hand {hand.name!r}: every pad must share rows, cols, pitch and skin width")
        g0 = self.geometries[0]
        # Stacked per-finger pad axes (rows: normal, e_u, e_v; fingertip frame) and radii.
        self._axes = np.stack([np.stack([g.normal, g.e_u, g.e_v]) for g in self.geometries])
        self._radius = np.array([g.radius_m for g in self.geometries])
        self._u_edges_s = g0.u_edges / (_SQRT2 * pads[0].skin_sigma_m)
        self._v_edges_s = g0.v_edges / (_SQRT2 * pads[0].skin_sigma_m)
        self._inv_s = 1.0 / (_SQRT2 * pads[0].skin_sigma_m)
        self._u_centres, self._v_centres = g0.u_centres, g0.v_centres
        self._fingers = np.arange(self.n_fingers)
        # Plain-Python copies for the per-step hot path.
        self._axes_list = self._axes.tolist()
        self._radius_list = self._radius.tolist()
        self._build_tables()
        o = self.options
        self._corrupts = o.noise_std_n > 0 or o.bits > 0 or o.dead_fraction > 0
        #: whether the tangential-force channel is read (the option, else every pad's ``measures_tangential``)
        self.tangential = bool(o.tangential) if o.tangential is not None else all(p.measures_tangential for p in pads)
        self._tangential_history: deque[np.ndarray] = deque(maxlen=o.latency_steps + 1)

    def reset(self, rng: np.random.Generator) -> None:
        """Draw dead taxels and clear the latency buffers."""
        self._rng = rng
        if self.options.dead_fraction > 0:
            self._dead = rng.random(self.shape) < self.options.dead_fraction
        else:
            self._dead = np.zeros(self.shape, dtype=bool)
        self._history.clear()
        self._tangential_history.clear()

    def ideal(self, finger: np.ndarray, directions_tip: np.ndarray, force_n: np.ndarray) -> np.ndarray:
        """Noise-free taxel forces (n_fingers, rows, cols) of contacts on given fingers.

        Args:
            finger: (n,) finger index of each contact.
            directions_tip: (n, 3) unit direction from the fingertip centre to the contact,
                in the fingertip frame.
            force_n: (n,) normal force of each contact (N, >= 0).
        """
        finger = np.asarray(finger, dtype=int)
        if finger.size == 0:
            return np.zeros(self.shape)
        # Chart coordinates (azimuthal-equidistant about each pad's centre), all contacts at once.
        proj = np.einsum("nkj,nj->nk", self._axes[finger], directions_tip)
        phi = np.arccos(np.clip(proj[:, 0], -1.0, 1.0))
        w = proj[:, 1:]
        rho = np.sqrt(w[:, 0] ** 2 + w[:, 1] ** 2)
        scale = self._radius[finger] * phi / np.maximum(rho, 1e-12)
        uv_s = w * (scale * self._inv_s)[:, None]
        # Gaussian skin spreading integrated over each taxel cell: products of erf differences.
        cu = np.diff(erf_fast(self._u_edges_s[None, :] - uv_s[:, :1]), axis=1)
        cv = np.diff(erf_fast(self._v_edges_s[None, :] - uv_s[:, 1:]), axis=1)
        per_contact = (0.25 * force_n)[:, None, None] * cu[:, :, None] * cv[:, None, :]
        onehot = (finger[None, :] == self._fingers[:, None]).astype(float)
        return np.tensordot(onehot, per_contact, axes=1)

    def from_world_contacts(
        self, finger: np.ndarray, normal_world: np.ndarray, force_n: np.ndarray, tip_xmat: np.ndarray
    ) -> np.ndarray:
        """Noise-free taxel forces of contacts given in the world frame.

        Args:
            finger: (n,) finger index of each fingertip contact.
            normal_world: (n, 3) contact normals pointing from the fingertip into the object.
            force_n: (n,) normal forces (N).
            tip_xmat: (n_fingers, 9) world orientations of the fingertip frames (``site_xmat``).
        """
        rot = tip_xmat[finger].reshape(-1, 3, 3)
        directions = np.einsum("nji,nj->ni", rot, normal_world)
        return self.ideal(finger, directions, force_n)

    def _corrupt(self, taxels: np.ndarray) -> np.ndarray:
        o = self.options
        if o.noise_std_n > 0:
            taxels = taxels + self._rng.normal(0.0, o.noise_std_n, size=taxels.shape)
        taxels = np.clip(taxels, 0.0, o.full_scale_n)
        if o.bits > 0:
            lsb = o.full_scale_n / (2**o.bits - 1)
            taxels = np.round(taxels / lsb) * lsb
        if o.dead_fraction > 0:
            taxels = np.where(self._dead, 0.0, taxels)
        return taxels

    def read(self, ideal_taxels: np.ndarray, summarise: bool = True) -> TactileFrame:
        """Apply the sensor model (noise, quantisation, dead taxels, latency) and summarise.

        Args:
            ideal_taxels: noise-free readings (n_fingers, rows, cols), N.
            summarise: compute centroids (otherwise zero; totals and contact flags always).
        """
        taxels = self._corrupt(ideal_taxels) if self._corrupts else np.minimum(ideal_taxels, self.options.full_scale_n)
        if self.options.latency_steps:
            self._history.append(taxels)
            taxels = self._history[0].copy()
        return self.summarise(taxels, centroids=summarise)

    def summarise(self, taxels: np.ndarray, centroids: bool = True) -> TactileFrame:
        """Totals, centroids (seed 003, eq. 9.19) and contact flags of a taxel array."""
        rows = taxels.sum(axis=-1)
        total = rows.sum(axis=-1)
        in_contact = total > self.options.contact_threshold_n
        if not centroids or not in_contact.any():
            uv, tip = np.zeros((self.n_fingers, 2)), np.zeros((self.n_fingers, 3))
        else:
            uv, tip = self._centroids(taxels, rows, total, in_contact)
        return TactileFrame(taxels=taxels, total_n=total, in_contact=in_contact, centroid_uv=uv, centroid_tip=tip)

    def summarise_rows(
        self, taxels: np.ndarray, centroids: bool = True
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`summarise` of (m, n_fingers, rows, cols) taxel arrays at once (the native vector env's saturated
        rows): ``(total_n (m, F), in_contact (m, F), centroid_uv (m, F, 2), centroid_tip (m, F, 3))``, row for row
        what :meth:`summarise` gives (the same operations; a row with no pad in contact has zero centroids)."""
        rows = taxels.sum(axis=-1)
        total = rows.sum(axis=-1)
        in_contact = total > self.options.contact_threshold_n
        m = taxels.shape[0]
        uv, tip = np.zeros((m, self.n_fingers, 2)), np.zeros((m, self.n_fingers, 3))
        live = in_contact.any(axis=1) if centroids else np.zeros(m, dtype=bool)
        if live.any():
            uv[live], tip[live] = self._centroids(taxels[live], rows[live], total[live], in_contact[live])
        return total, in_contact, uv, tip

    def _centroids(
        self, taxels: np.ndarray, rows: np.ndarray, total: np.ndarray, in_contact: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Contact centroids of taxel arrays (..., F, rows, cols) with their row sums and totals: in the pad chart
        (..., F, 2) and on the fingertip sphere (..., F, 3), zero where a pad is not in contact."""
        inv = np.where(in_contact, 1.0 / np.maximum(total, 1e-12), 0.0)
        # seed 003, eq. 9.19: x_cof = sum_i x_i sum_j p_ij / sum_ij p_ij, y_cof likewise.
        uv = np.stack([rows @ self._u_centres, taxels.sum(axis=-2) @ self._v_centres], axis=-1) * inv[..., None]
        # Map the chart point onto the fingertip sphere (inverse azimuthal-equidistant projection).
        rho = np.sqrt(uv[..., 0] ** 2 + uv[..., 1] ** 2)
        phi = rho / self._radius
        t = uv / np.maximum(rho, 1e-12)[..., None]
        a = self._axes
        d = np.cos(phi)[..., None] * a[:, 0] + np.sin(phi)[..., None] * (t[..., :1] * a[:, 1] + t[..., 1:] * a[:, 2])
        return uv, d * (self._radius * in_contact)[..., None]

    def metadata(self) -> dict:
        """Taxel layout for dataset metadata: positions and normals per fingertip (fingertip frame)."""
        return {
            "unit": "N",
            "shape": list(self.shape),
            "taxel_positions_tip_m": [g.taxel_positions().tolist() for g in self.geometries],
            "taxel_normals_tip": [g.taxel_normals().tolist() for g in self.geometries],
            "pitch_m": [g.pad.pitch_m for g in self.geometries],
            "skin_sigma_m": [g.pad.skin_sigma_m for g in self.geometries],
        }
