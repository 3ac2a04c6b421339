"""The SDH2 fingertip pad: a planar part and a curved part, 68 texels (seed 004, section 4.1, fig. 10).

Geometry (in the pad frame of :mod:`dexgym.sdh2.hand`: +x the gripping side, +z along the distal
phalanx, +y along the joint axis). The sensing surface is a profile in the x-z plane extruded along
y: a **planar part** 16 mm long at ``x = 13 mm`` starting 15 mm above the distal joint axis, then a
**curved part** of radius 60 mm tangent to it, bending away from the gripping side. Its chart is
``(s, w)``: ``s`` the arc length along the profile from the pad's lower edge (m), ``w`` the
lateral coordinate along +y (m).

Texels (the paper's numbers are inconsistent: 5 x 6 + 8 x 4 = 62, not the 68 it states). We keep
its total and its "6 wide in the lower part, 4 in the upper part": **13 rows**, rows 1-5 on the
planar part and rows 6-13 on the curved part (as the paper), **rows 1-8 six texels wide, rows 9-13
four wide** (centred): 8 x 6 + 5 x 4 = 68. Row pitch 3.2 mm of arc length (16 mm / 5 rows, kept on
the curve: the curved part spans 25.6 mm, 24.4 deg), column pitch 3.4 mm (the SDH2's texel size).
Readings are an array (13, 6) per pad; the 10 cells outside the pad (rows 9-13, columns 1 and 6)
always read 0 (:data:`TEXEL_MASK`).

How a reading is made (the Gaussian-skin approach of :mod:`dexgym.tactile`, on this chart):

* Each solver contact between the pad and the object carries a normal force ``f_n``. Its position
  is mapped to the chart coordinate ``s`` (projection on the profile).
* Contacts of the pad's (one, convex) solid with one convex object piece bound a single contact patch
  (two convex solids meet in one convex region; MuJoCo reports its vertices for flat faces). The patch's
  pressure along ``s`` is the linear one with the contacts' resultant and moment (a triangle at the
  loaded end when a linear pressure would turn negative), integrated over the rows exactly; a
  lone contact stays a point. So a flat face pressed on the planar part loads the whole overlap,
  not just its corners.
* Along ``s`` the elastomer skin spreads the load as a Gaussian of ``skin_sigma_m`` = 1.5 mm,
  integrated exactly over each row (erf differences).
* Along ``w`` the load is not a point: the object is a prism extruded along the same axis as the
  pad and held in the fingers' plane, so every contact is a *line* across the object's thickness,
  of uniform pressure. The lateral profile is that line (``[-t/2, t/2]``) convolved with the skin's
  Gaussian and integrated over each column, in closed form; it is the same for every contact of
  an episode and is computed once per object.

Hence a pressed object lights several texels (a line of columns, two or three rows), the texels
sum to the solver's normal force less only the load that falls outside the sensing area, and a
reading costs one erf table look-up per contact and row. Options (:class:`TactileOptions`) add
noise, 12-bit quantisation over 0-3 N per texel (the default, as the SDH2), saturation, dead
texels and latency.
"""

from __future__ import annotations

import functools
import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from dexgym.tactile import TactileOptions, TactileReading, erf, erf_fast

PAD_OFFSET_M = 0.013
PAD_START_M = 0.015
FLAT_LENGTH_M = 0.016
CURVE_RADIUS_M = 0.060
ROW_PITCH_M = 0.0032
COL_PITCH_M = 0.0034
N_ROWS = 13
N_COLS = 6
FLAT_ROWS = 5
WIDE_ROWS = 8
NARROW_COLS = 4
PAD_DEPTH_M = 0.008
SKIN_SIGMA_M = 0.0015
PAD_LENGTH_M = N_ROWS * ROW_PITCH_M
CURVE_ANGLE_RAD = (PAD_LENGTH_M - FLAT_LENGTH_M) / CURVE_RADIUS_M

#: (13, 6) which cells of the reading array are texels (68 of 78)
TEXEL_MASK = np.ones((N_ROWS, N_COLS), dtype=bool)
TEXEL_MASK[WIDE_ROWS:, [0, N_COLS - 1]] = False
N_TEXELS = int(TEXEL_MASK.sum())

#: default sensor model: 12-bit readings over 0-3 N per texel (seed 004, section 4.1)
SDH2_TACTILE_DEFAULTS = {"bits": 12, "full_scale_n": 3.0}

_SQRT2 = math.sqrt(2.0)
_SQRT_PI = math.sqrt(math.pi)


def surface_point(s_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pad-frame profile points ``(x, z)`` and outward unit normals ``(n_x, n_z)`` at arc lengths ``s``.

    Arc lengths outside ``[0, PAD_LENGTH_M]`` extend the planar part downwards and the arc upwards.
    """
    s = np.asarray(s_m, dtype=float)
    theta = np.maximum(s - FLAT_LENGTH_M, 0.0) / CURVE_RADIUS_M
    on_arc = s > FLAT_LENGTH_M
    z_top = PAD_START_M + FLAT_LENGTH_M
    cos, sin = np.cos(theta), np.sin(theta)
    points, normals = np.empty((*s.shape, 2)), np.empty((*s.shape, 2))
    points[..., 0] = np.where(on_arc, PAD_OFFSET_M - CURVE_RADIUS_M * (1.0 - cos), PAD_OFFSET_M)
    points[..., 1] = np.where(on_arc, z_top + CURVE_RADIUS_M * sin, PAD_START_M + s)
    normals[..., 0] = np.where(on_arc, cos, 1.0)
    normals[..., 1] = np.where(on_arc, sin, 0.0)
    return points, normals


def chart_s(x_m: np.ndarray, z_m: np.ndarray) -> np.ndarray:
    """Arc length ``s`` (m) of the profile point nearest to pad-frame points ``(x, z)``."""
    x = np.asarray(x_m, dtype=float)
    z = np.asarray(z_m, dtype=float)
    z_top = PAD_START_M + FLAT_LENGTH_M
    theta = np.arctan2(z - z_top, x - (PAD_OFFSET_M - CURVE_RADIUS_M))
    return np.where(z > z_top, FLAT_LENGTH_M + CURVE_RADIUS_M * theta, z - PAD_START_M)


def row_edges_m() -> np.ndarray:
    """(14,) arc-length edges of the texel rows (m), row 1 first."""
    return np.arange(N_ROWS + 1) * ROW_PITCH_M


def row_centres_m() -> np.ndarray:
    e = row_edges_m()
    return 0.5 * (e[1:] + e[:-1])


def column_edges_m(n_cols: int) -> np.ndarray:
    """Lateral edges (m) of ``n_cols`` centred columns."""
    return (np.arange(n_cols + 1) - n_cols / 2.0) * COL_PITCH_M


def column_centres_m() -> np.ndarray:
    """(6,) lateral centres of the six columns (m); narrow rows use the middle four."""
    e = column_edges_m(N_COLS)
    return 0.5 * (e[1:] + e[:-1])


def collision_profiles() -> list[tuple[np.ndarray, float]]:
    """Convex x-z profiles of the pad's lower and upper parts and their half widths (m).

    The lower part carries rows 1-8 (planar part + first three curved rows, 6 texels wide), the
    upper one rows 9-13 (4 wide). Each is the region between the sensing surface and a back face
    ``PAD_DEPTH_M`` behind the planar part: convex, since the surface bends away from the object.
    """
    out = []
    for s0, s1, n_cols in (
        (0.0, WIDE_ROWS * ROW_PITCH_M, N_COLS),
        (WIDE_ROWS * ROW_PITCH_M, PAD_LENGTH_M, NARROW_COLS),
    ):
        n_arc = 2 + int(np.ceil((s1 - max(s0, FLAT_LENGTH_M)) / 0.001))
        s = np.unique(np.concatenate([[s0, s1], np.linspace(max(s0, FLAT_LENGTH_M), s1, n_arc)]))
        s = s[(s >= s0) & (s <= s1)]
        front, _ = surface_point(s)
        back_x = PAD_OFFSET_M - PAD_DEPTH_M
        back = np.array([[back_x, front[-1, 1]], [back_x, front[0, 1]]])
        out.append((np.concatenate([front, back]), n_cols * COL_PITCH_M / 2.0))
    return out


def collision_vertices() -> np.ndarray:
    """Vertices (pad frame, m) of the pad's one convex collision mesh: both parts' profiles extruded
    along y, 6 and 4 texels wide; MuJoCo takes their convex hull.

    One solid, not two: where two solids met (at s = 25.6 mm) a curved object pressed there touched
    both, the solver put an edge contact on the lower one (13.7 deg off the flat part's normal where
    the profile's is 9.5 deg), and the pads' estimate of the contact angle was off by 0.9-1.7 deg
    there (benchmarks/README.md, seed 004). The hull keeps the front profile; it is 6 texels wide
    over rows 1-8 and its sides taper to 4 at the pad's top over rows 9-13.
    """
    verts = [[x, w, z] for profile, half_w in collision_profiles() for x, z in profile for w in (-half_w, half_w)]
    return np.asarray(verts, dtype=float)


def texel_positions() -> np.ndarray:
    """(13, 6, 3) texel centres on the pad surface, pad frame (m); masked cells included."""
    pts, _ = surface_point(row_centres_m())
    w = column_centres_m()
    out = np.zeros((N_ROWS, N_COLS, 3))
    out[:, :, 0] = pts[:, None, 0]
    out[:, :, 1] = w[None, :]
    out[:, :, 2] = pts[:, None, 1]
    return out


def texel_normals() -> np.ndarray:
    """(13, 6, 3) outward unit normals at the texel centres, pad frame."""
    _, nrm = surface_point(row_centres_m())
    out = np.zeros((N_ROWS, N_COLS, 3))
    out[:, :, 0] = nrm[:, None, 0]
    out[:, :, 2] = nrm[:, None, 1]
    return out


def _erf_antiderivative(x: np.ndarray) -> np.ndarray:
    return x * erf(x) + np.exp(-x * x) / _SQRT_PI


def lateral_profile(thickness_m: float, sigma_m: float = SKIN_SIGMA_M) -> np.ndarray:
    """(13, 6) share of a contact line's load that each texel column receives, row by row.

    A uniform line load over ``[-t/2, t/2]`` convolved with the skin's Gaussian, integrated over each
    column: ``(1/t) int_{-t/2}^{t/2} 0.5 [erf((e_{c+1} - w)/a) - erf((e_c - w)/a)] dw`` with
    ``a = sqrt(2) sigma``, in closed form through ``int erf = x erf(x) + exp(-x^2)/sqrt(pi)``.
    """
    if not (np.isfinite(thickness_m) and thickness_m >= 0):
        raise ValueError(f"thickness_m={thickness_m!r} must be a non-negative length in metres")
    a = _SQRT2 * sigma_m
    out = np.zeros((N_ROWS, N_COLS))
    for rows, n_cols, cols in (
        (slice(0, WIDE_ROWS), N_COLS, slice(0, N_COLS)),
        (slice(WIDE_ROWS, N_ROWS), NARROW_COLS, slice(1, 1 + NARROW_COLS)),
    ):
        e = column_edges_m(n_cols)
        if thickness_m < 1e-9:
            share = 0.5 * np.diff(erf(e / a))
        else:
            h = thickness_m / 2.0
            g = a * (_erf_antiderivative((e + h) / a) - _erf_antiderivative((e - h) / a))  # int over w of erf((e-w)/a)
            share = 0.5 * np.diff(g) / thickness_m
        out[rows, cols] = share[None, :]
    return out


class RowTables:
    """Row loads of point loads and of linear pressures along ``s``, tabulated (the per-step hot path).

    For a unit point load at ``s`` the share of row ``r`` is
    ``P_r(s) = 0.5 [erf((e_{r+1} - s)/a) - erf((e_r - s)/a)]`` (``a = sqrt(2) sigma``). A pressure
    ``p(x) = alpha + beta x`` over ``[s0, s1]`` loads row ``r`` with
    ``alpha (G_r(s1) - G_r(s0)) + beta (H_r(s1) - H_r(s0))``, ``G_r(s) = int_{-inf}^s P_r``
    (closed form) and ``H_r(s) = int_{-inf}^s x P_r(x) dx`` (trapezoid rule). Tables every
    ``step_m`` (nearest entry), as tuples for plain-Python arithmetic over a handful of contacts.
    """

    def __init__(self, sigma_m: float = SKIN_SIGMA_M, step_m: float = 2e-5) -> None:
        a = _SQRT2 * sigma_m
        e = row_edges_m()
        self.s0 = float(e[0] - 6 * sigma_m)
        x = np.arange(self.s0, e[-1] + 6 * sigma_m + step_m, step_m)
        self.step, self.last = step_m, len(x) - 1
        p = 0.5 * np.diff(erf((e[None, :] - x[:, None]) / a), axis=1)
        # G: int_{-inf}^{x} 0.5 erf((e - t)/a) dt = -(a/2) F((e - x)/a) + const, F(u) = u erf u + exp(-u^2)/sqrt(pi)
        u = (e[None, :] - x[:, None]) / a
        g_edge = -0.5 * a * (u * erf(u) + np.exp(-u * u) / _SQRT_PI)
        g = np.diff(g_edge, axis=1)
        g -= g[0]
        xp = x[:, None] * p
        h = np.concatenate([np.zeros((1, N_ROWS)), np.cumsum(0.5 * (xp[1:] + xp[:-1]) * step_m, axis=0)])
        self.point = [tuple(r) for r in p.tolist()]
        self.g = [tuple(r) for r in g.tolist()]
        self.h = [tuple(r) for r in h.tolist()]

    def index(self, s: float) -> int:
        i = int((s - self.s0) / self.step + 0.5)
        return 0 if i < 0 else (self.last if i > self.last else i)


def group_loads(
    groups: list[tuple[int, float, float, float, float, int]], tables: RowTables, min_length_m: float = 2e-4
) -> list[list[float]]:
    """Row loads (2 x 13, N) of contact groups along the pads.

    Args:
        groups: per (pad solid, object piece) pair ``(pad, total_n, centroid_s, s_min, s_max, count)``.
            Two convex solids meet in one convex patch, so a pair's contacts bound one patch; its
            pressure is the linear one with the contacts' resultant and centroid, or -- when a linear
            pressure would turn negative -- a triangle at the loaded end, 3 |centroid - end| long
            (same resultant and centroid). A lone contact, or a patch under ``min_length_m``, is a point.
        tables: the row tables.
    """
    rows = [[0.0] * N_ROWS, [0.0] * N_ROWS]
    point, gt, ht, idx = tables.point, tables.g, tables.h, tables.index
    for pad, total, c, lo, hi, count in groups:
        acc = rows[pad]
        length = hi - lo
        if count < 2 or length <= min_length_m:
            for r, w in enumerate(point[idx(c)]):
                acc[r] += total * w
            continue
        mid = 0.5 * (lo + hi)
        delta = c - mid
        if abs(delta) <= length / 6.0:  # linear pressure (F/L)(1 + 12 delta (x - mid) / L^2) on [lo, hi]
            beta = 12.0 * total * delta / length**3
            alpha = total / length - beta * mid
            s0, s1 = lo, hi
        else:  # triangle of length 3 |c - end| from the loaded end
            end = lo if delta < 0 else hi
            span = 3.0 * abs(c - end)
            peak = 2.0 * total / span
            if delta < 0:
                s0, s1 = end, end + span
                alpha, beta = peak * (1.0 + end / span), -peak / span
            else:
                s0, s1 = end - span, end
                alpha, beta = peak * (1.0 - end / span), peak / span
        i0, i1 = idx(s0), idx(s1)
        g0, g1, h0, h1 = gt[i0], gt[i1], ht[i0], ht[i1]
        for r in range(N_ROWS):
            acc[r] += alpha * (g1[r] - g0[r]) + beta * (h1[r] - h0[r])
    return rows


@functools.lru_cache(maxsize=4)
def _tables(sigma_m: float) -> RowTables:
    return RowTables(sigma_m)


@dataclass
class PadReading(TactileReading):
    """One reading of both pads (f1 first): a :class:`~dexgym.tactile.reading.TactileReading` (``taxels``: (2, 13, 6)
    normal force per texel in N, masked cells 0; ``total_n``: (2,) the sum over each pad, the contact force of
    seed 004, section 2.2; ``in_contact``: (2,) the pad total above the contact threshold) and the pad's extras.

    Attributes:
        s_m: (2,) force-weighted barycentre of the active texels along the pad (arc length, m);
            0 without contact.
        active: (2,) number of active texels (above the contact threshold).
        saturated: (2,) some active texel reads its full scale.
    """

    s_m: np.ndarray
    active: np.ndarray
    saturated: np.ndarray


class PadSensor:
    """The two fingertip pads of the planar fingers: solver contacts -> texel forces (see module doc).

    Args:
        options: sensor model (default: 12 bits over 0-3 N per texel).
        thickness_m: the object's extrusion thickness (m), the length of every contact line.
        sigma_m: skin spreading (m).
    """

    n_pads = 2

    def __init__(
        self, options: TactileOptions | None = None, thickness_m: float = 0.01, sigma_m: float = SKIN_SIGMA_M
    ) -> None:
        self.options = options or TactileOptions(**SDH2_TACTILE_DEFAULTS)
        self.sigma_m = float(sigma_m)
        self.shape = (self.n_pads, N_ROWS, N_COLS)
        self._edges_s = row_edges_m() / (_SQRT2 * self.sigma_m)
        self._inv_a = 1.0 / (_SQRT2 * self.sigma_m)
        self._row_centres = row_centres_m()
        self._mask = TEXEL_MASK
        self._dead = np.zeros(self.shape, dtype=bool)
        self._history: deque[np.ndarray] = deque(maxlen=self.options.latency_steps + 1)
        self._rng = np.random.default_rng(0)
        o = self.options
        self._corrupts = o.noise_std_n > 0 or o.bits > 0 or o.dead_fraction > 0
        self._lsb = o.full_scale_n / (2**o.bits - 1) if o.bits > 0 else 0.0
        self.tables = _tables(self.sigma_m)
        self.set_thickness(thickness_m)

    def set_thickness(self, thickness_m: float) -> None:
        """Set the contact-line length (the object's thickness, m) and its lateral profile."""
        self.thickness_m = float(thickness_m)
        self.profile = lateral_profile(self.thickness_m, self.sigma_m)
        self._row_share = self.profile.sum(axis=1)  # lateral share kept by each row

    def reset(self, rng: np.random.Generator) -> None:
        """Draw dead texels (among the 68) and clear the latency buffer."""
        self._rng = rng
        o = self.options
        self._dead = (rng.random(self.shape) < o.dead_fraction) & self._mask if o.dead_fraction > 0 else self._dead * 0
        self._history.clear()

    def ideal(self, pad: np.ndarray, s_m: np.ndarray, force_n: np.ndarray) -> np.ndarray:
        """Noise-free texel forces (2, 13, 6) of contacts at arc lengths ``s_m`` with normal forces ``force_n``.

        Args:
            pad: (n,) pad index (0 = f1, 1 = f3) of each contact.
            s_m: (n,) chart arc length of each contact (m).
            force_n: (n,) normal force of each contact (N, >= 0).
        """
        rows = np.zeros((self.n_pads, N_ROWS))
        if len(force_n):
            x = np.asarray(s_m, dtype=float)[:, None] * self._inv_a
            share = 0.5 * np.diff(erf_fast(self._edges_s[None, :] - x), axis=1)  # (n, 13) along s
            np.add.at(rows, np.asarray(pad, dtype=int), share * np.asarray(force_n, dtype=float)[:, None])
        return rows[:, :, None] * self.profile[None, :, :]

    def read_groups(self, groups: list[tuple[int, float, float, float, float, int]], ideal: bool = False) -> PadReading:
        """The reading of both pads from contact groups (see :func:`group_loads`): the per-step path.

        ``ideal``: without the random imperfections (noise, dead texels) and the latency -- the pads
        as a noise-free sensor of the same range and resolution (the env's start uses it).
        """
        rows = np.array(group_loads(groups, self.tables)) if groups else np.zeros((self.n_pads, N_ROWS))
        return self.summarise(self.corrupt(rows[:, :, None] * self.profile[None, :, :], ideal=ideal))

    def corrupt(self, taxels: np.ndarray, ideal: bool = False) -> np.ndarray:
        """The sensor model: noise, saturation, quantisation, dead texels, latency (then masked).

        ``ideal``: saturation, quantisation and the mask only (no random draws, no latency buffer).
        """
        o = self.options
        if o.noise_std_n > 0 and not ideal:
            taxels = taxels + self._rng.normal(0.0, o.noise_std_n, size=taxels.shape)
        taxels = np.clip(taxels, 0.0, o.full_scale_n)
        if o.bits > 0:
            taxels = np.round(taxels / self._lsb) * self._lsb
        if o.dead_fraction > 0 and not ideal:
            taxels = np.where(self._dead, 0.0, taxels)
        taxels = taxels * self._mask
        if o.latency_steps and not ideal:
            self._history.append(taxels)
            taxels = self._history[0].copy()
        return taxels

    def read(self, pad: np.ndarray, s_m: np.ndarray, force_n: np.ndarray) -> PadReading:
        """The reading of both pads for the given contacts (see :meth:`ideal` and :meth:`corrupt`)."""
        return self.summarise(self.corrupt(self.ideal(pad, s_m, force_n)))

    def summarise(self, taxels: np.ndarray, threshold_n: float | None = None) -> PadReading:
        """Totals, active texels and their force-weighted barycentre along the pad (seed 004, section 2.2).

        Args:
            taxels: (2, 13, 6) texel forces (N).
            threshold_n: a texel is active above this force (default: the contact threshold / 10,
                and at least one quantisation step).
        """
        o = self.options
        thr = max(o.contact_threshold_n / 10.0, self._lsb) if threshold_n is None else threshold_n
        active = taxels > thr
        f = np.where(active, taxels, 0.0)
        rows = f.sum(axis=2)
        total = rows.sum(axis=1)
        in_contact = total > o.contact_threshold_n
        s = np.where(in_contact, rows @ self._row_centres / np.maximum(total, 1e-12), 0.0)
        saturated = (taxels >= o.full_scale_n - 0.5 * max(self._lsb, 1e-9)).any(axis=(1, 2)) & in_contact
        return PadReading(
            taxels=taxels, total_n=total, in_contact=in_contact, s_m=s, active=active.sum(axis=(1, 2)),
            saturated=saturated,
        )  # fmt: skip

    def metadata(self) -> dict:
        """Texel layout (pad frame of each finger), for datasets: positions, normals, mask."""
        pos, nrm = texel_positions(), texel_normals()
        return {
            "unit": "N",
            "shape": list(self.shape),
            "taxel_positions_tip_m": [pos.tolist()] * self.n_pads,
            "taxel_normals_tip": [nrm.tolist()] * self.n_pads,
            "texel_mask": TEXEL_MASK.tolist(),
            "row_pitch_m": ROW_PITCH_M,
            "col_pitch_m": COL_PITCH_M,
            "skin_sigma_m": self.sigma_m,
            "object_thickness_m": self.thickness_m,
        }
