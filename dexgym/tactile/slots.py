"""The fingertip pads' per-step fast path: a reading straight from MuJoCo's contact-sensor slots.

:class:`SlotReadout` is the part of :class:`~dexgym.tactile.fingertip.TactileSensor` that the envs call every
control step (:class:`dexgym.envs.fingertip_reader.FingertipReader`): plain Python over the handful of contacts a
step has, with the skin's cell weights tabulated, because numpy's per-call overhead would cost more than the
arithmetic. It computes exactly what the sensor model's reference path (``ideal`` then ``read``) computes
(``tests/test_tactile.py``); with noise, quantisation, dead taxels or latency the ideal taxels go through that
path.
"""

from __future__ import annotations

import math

import numpy as np

from dexgym.tactile.options import erf
from dexgym.tactile.reading import TactileFrame

_SQRT2 = np.sqrt(2.0)

#: grid step of the tabulated cell weights, in units of sqrt(2) skin sigma
_TABLE_STEP = 0.004


class SlotReadout:
    """Mixin of :class:`~dexgym.tactile.fingertip.TactileSensor` (needs its geometry, options and
    ``read`` / ``summarise``)."""

    def _build_tables(self) -> None:
        """Cell-weight tables for the hot path.

        For a unit load at scaled chart coordinate x = u / (sqrt(2) sigma), the share of row i
        is ``0.5 (erf(e_{i+1} - x) - erf(e_i - x))``. We tabulate it, with its sum and its
        centre-weighted sum, every ``_TABLE_STEP`` in x (nearest entry: < 0.2 % of the load
        per taxel), so a contact costs two look-ups instead of ten erf evaluations.
        """
        pad = self.geometries[0].pad
        s = _SQRT2 * pad.skin_sigma_m
        tables = []
        for edges, centres in ((self._u_edges_s, self._u_centres), (self._v_edges_s, self._v_centres)):
            x = np.arange(edges[0] - 5.0, edges[-1] + 5.0 + _TABLE_STEP, _TABLE_STEP)
            w = 0.5 * np.diff(erf(edges[None, :] - x[:, None]), axis=1)
            full = np.concatenate([w, w.sum(axis=1, keepdims=True), (w @ centres)[:, None]], axis=1)
            tables.append([tuple(row) for row in full.tolist()])
            self._table_x0 = float(x[0])
            self._table_last = len(x) - 1
        self._u_table, self._v_table = tables
        self._inv_s = 1.0 / s

    def read_contacts(
        self, slots: list[float], tip_xmat: list[list[float]], stride: int, width: int, centroids: bool = True
    ) -> tuple[TactileFrame, np.ndarray | None]:
        """One step's reading from the contact-sensor slots: the taxel frame and, with the shear
        channel (``tangential``), the (n_fingers, 3) tangential forces (else None).

        ``tip_xmat`` empty means no fingertip touches: the frame is then the all-zero reading (it
        still passes through the sensor model: noise, latency -- and a pad whose noise sums above the
        contact threshold gets the centroid of its noise, as any other reading). Args as :meth:`read_slots`.
        """
        if tip_xmat:
            frame = self.read_slots(slots, tip_xmat, stride, width, centroids=centroids)
        elif self._corrupts or self.options.latency_steps:
            frame = self.read(np.zeros(self.shape), summarise=centroids)
        else:  # nothing touches, nothing corrupts it: the all-zero reading that read() would summarise
            n = self.n_fingers
            frame = TactileFrame(
                taxels=np.zeros(self.shape), total_n=np.zeros(n), in_contact=np.zeros(n, dtype=bool),
                centroid_uv=np.zeros((n, 2)), centroid_tip=np.zeros((n, 3)),
            )  # fmt: skip
        tangential = self.read_tangential(slots, tip_xmat, stride, width) if self.tangential else None
        return frame, tangential

    def read_slots(
        self, slots: list[float], tip_xmat: list[list[float]], stride: int, width: int, centroids: bool = True
    ) -> TactileFrame:
        """The tactile reading from MuJoCo contact-sensor slots (the per-step hot path).

        Plain Python over a handful of contacts, where numpy's per-call overhead would
        cost more than the arithmetic; totals and centroids follow analytically from the
        separable cell weights. With noise, quantisation, dead taxels or latency the ideal
        readings go through :meth:`read` instead.

        Args:
            slots: the fingertip contact sensors' data, flat; finger k's slot s starts at
                ``k * stride + s * width`` and holds (found, f_n, f_t1, f_t2, pos 3,
                normal 3, ...), the normal pointing from the fingertip into the object.
            tip_xmat: per finger the 9 entries of the fingertip frame's world orientation.
            stride, width: the slot layout.
            centroids: compute the contact centroids (else zeros).
        """
        n_f, rows, cols = self.shape
        acos, sqrt = math.acos, math.sqrt
        ut, vt = self._u_table, self._v_table
        x0, last, inv_h = self._table_x0, self._table_last, 1.0 / _TABLE_STEP
        zero_u, zero_v = (0.0,) * (rows + 2), (0.0,) * (cols + 2)
        cu_rows, cv_rows, weight = [zero_u] * n_f, [zero_v] * n_f, [0.0] * n_f
        extra = []
        total, mom_u, mom_v = [0.0] * n_f, [0.0] * n_f, [0.0] * n_f
        n_slots = stride // width
        for f in range(n_f):
            base = f * stride
            found = int(slots[base])
            if found <= 0:
                continue
            r0, r1, r2, r3, r4, r5, r6, r7, r8 = tip_xmat[f]
            (a0x, a0y, a0z), (a1x, a1y, a1z), (a2x, a2y, a2z) = self._axes_list[f]
            k_r = self._radius_list[f] * self._inv_s
            for s_ in range(min(n_slots, found)):
                b = base + s_ * width
                fn = slots[b + 1]
                if fn <= 0.0:
                    continue
                nx, ny, nz = slots[b + 7], slots[b + 8], slots[b + 9]
                # contact direction in the fingertip frame (R^T n), then in the pad's axes
                dx = r0 * nx + r3 * ny + r6 * nz
                dy = r1 * nx + r4 * ny + r7 * nz
                dz = r2 * nx + r5 * ny + r8 * nz
                c = a0x * dx + a0y * dy + a0z * dz
                w0 = a1x * dx + a1y * dy + a1z * dz
                w1 = a2x * dx + a2y * dy + a2z * dz
                rho = sqrt(w0 * w0 + w1 * w1)
                # azimuthal-equidistant chart, scaled by sqrt(2) sigma
                k = k_r * acos(max(-1.0, min(1.0, c))) / max(rho, 1e-12)
                iu = int((w0 * k - x0) * inv_h + 0.5)
                iv = int((w1 * k - x0) * inv_h + 0.5)
                cu = ut[0 if iu < 0 else (last if iu > last else iu)]
                cv = vt[0 if iv < 0 else (last if iv > last else iv)]
                total[f] += fn * cu[rows] * cv[cols]
                mom_u[f] += fn * cu[rows + 1] * cv[cols]
                mom_v[f] += fn * cu[rows] * cv[cols + 1]
                if weight[f] == 0.0:
                    cu_rows[f], cv_rows[f], weight[f] = cu, cv, fn
                else:
                    extra.append((f, fn, cu[:rows], cv[:cols]))
        cu_arr = np.array(cu_rows)[:, :rows] * np.array(weight)[:, None]
        taxels = cu_arr[:, :, None] * np.array(cv_rows)[:, None, :cols]
        for f, fn, cu, cv in extra:
            taxels[f] += fn * np.outer(cu, cv)
        if self._corrupts or self.options.latency_steps:
            return self.read(taxels, summarise=centroids)
        full = self.options.full_scale_n
        if max(total) > full and taxels.max() > full:
            return self.summarise(np.minimum(taxels, full), centroids=centroids)
        thr = self.options.contact_threshold_n
        contact = [t > thr for t in total]
        uv = [[0.0, 0.0]] * n_f
        tip = [[0.0, 0.0, 0.0]] * n_f
        if centroids:
            cos, sin = math.cos, math.sin
            for f in range(n_f):
                if not contact[f]:
                    continue
                # seed 003, eq. 9.19 (centroid of the taxel pressures), then onto the sphere
                u, v = mom_u[f] / total[f], mom_v[f] / total[f]
                uv[f] = [u, v]
                rho = sqrt(u * u + v * v)
                r = self._radius_list[f]
                cp, sp = cos(rho / r), sin(rho / r) / max(rho, 1e-12)
                (nx, ny, nz), (ax, ay, az), (bx, by, bz) = self._axes_list[f]
                tip[f] = [
                    r * (cp * nx + sp * (u * ax + v * bx)),
                    r * (cp * ny + sp * (u * ay + v * by)),
                    r * (cp * nz + sp * (u * az + v * bz)),
                ]
        return TactileFrame(
            taxels=taxels, total_n=np.array(total), in_contact=np.array(contact), centroid_uv=np.array(uv),
            centroid_tip=np.array(tip),
        )  # fmt: skip

    def read_tangential(self, slots: list[float], tip_xmat: list[list[float]], stride: int, width: int) -> np.ndarray:
        """(n_fingers, 3) tangential force (N) each pad applies to the object, fingertip frame.

        Per contact slot (layout of :meth:`read_slots`: found, f_n, f_t1, f_t2, pos, normal, tangent 1, ...)
        the force in the contact frame has the tangential part ``f_t1 t1 + f_t2 (n x t1)`` (world), summed
        per fingertip and rotated into its frame; then the sensor's noise and latency.
        """
        n_f = self.n_fingers
        out = [[0.0, 0.0, 0.0] for _ in range(n_f)]
        n_slots = stride // width
        for f in range(n_f):
            base = f * stride
            found = int(slots[base])
            if found <= 0:
                continue
            vx = vy = vz = 0.0
            for s_ in range(min(n_slots, found)):
                b = base + s_ * width
                if slots[b + 1] <= 0.0:
                    continue
                f1, f2 = slots[b + 2], slots[b + 3]
                nx, ny, nz = slots[b + 7], slots[b + 8], slots[b + 9]
                ax, ay, az = slots[b + 10], slots[b + 11], slots[b + 12]
                bx, by, bz = ny * az - nz * ay, nz * ax - nx * az, nx * ay - ny * ax  # t2 = n x t1
                vx += f1 * ax + f2 * bx
                vy += f1 * ay + f2 * by
                vz += f1 * az + f2 * bz
            r0, r1, r2, r3, r4, r5, r6, r7, r8 = tip_xmat[f]
            out[f] = [r0 * vx + r3 * vy + r6 * vz, r1 * vx + r4 * vy + r7 * vz, r2 * vx + r5 * vy + r8 * vz]
        tangential = np.array(out)
        if self.options.noise_std_n > 0:
            tangential = tangential + self._rng.normal(0.0, self.options.noise_std_n, size=tangential.shape)
        if self.options.latency_steps:
            self._tangential_history.append(tangential)
            tangential = self._tangential_history[0].copy()
        return tangential
