"""Tactile readings of N simulations at once: :meth:`TactileSensor.read_slots`, vectorised in numpy.

The single environment reads its pads contact by contact in plain Python (a handful of contacts,
where numpy's per-call overhead would cost more than the arithmetic). For N simulations the same
computation runs once over every (simulation, finger, slot) contact as numpy arrays, in the same
floating-point operation order, with the C library's ``acos``/``cos``/``sin`` (see
:mod:`dexgym.vector._exact`), so the readings are bit-identical to N single environments.

The sensor model (noise, quantisation, dead taxels, latency) and saturated pads go through the
scalar :meth:`TactileSensor.read` / :meth:`TactileSensor.summarise` per simulation, with each
simulation's own random generator, dead-taxel mask and latency buffer swapped into the sensor:
those options draw random numbers per simulation in the scalar order, so they are not vectorised.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from dexgym.tactile import _TABLE_STEP, TactileFrame, TactileSensor
from dexgym.vector._exact import py_acos, py_cos, py_sin


@dataclass
class TactileBatch:
    """The tactile reading of N simulations (the fields of :class:`~dexgym.tactile.TactileFrame`, batched).

    Attributes:
        taxels: (N, n_fingers, rows, cols) normal force per taxel (N).
        total_n: (N, n_fingers) pad totals (N).
        centroid_uv: (N, n_fingers, 2) chart centroids (m).
        centroid_tip: (N, n_fingers, 3) centroids on the fingertip surface, fingertip frame (m).
        in_contact: (N, n_fingers) bool.
    """

    taxels: np.ndarray
    total_n: np.ndarray
    centroid_uv: np.ndarray
    centroid_tip: np.ndarray
    in_contact: np.ndarray

    @classmethod
    def zeros(cls, n: int, shape: tuple[int, int, int]) -> TactileBatch:
        f = shape[0]
        return cls(
            np.zeros((n, *shape)), np.zeros((n, f)), np.zeros((n, f, 2)), np.zeros((n, f, 3)), np.zeros((n, f), bool)
        )

    def set_row(self, i: int, frame: TactileFrame) -> None:
        self.taxels[i] = frame.taxels
        self.total_n[i] = frame.total_n
        self.centroid_uv[i] = frame.centroid_uv
        self.centroid_tip[i] = frame.centroid_tip
        self.in_contact[i] = frame.in_contact

    def row(self, i: int) -> TactileFrame:
        return TactileFrame(
            taxels=self.taxels[i].copy(),
            total_n=self.total_n[i].copy(),
            in_contact=self.in_contact[i].copy(),
            centroid_uv=self.centroid_uv[i].copy(),
            centroid_tip=self.centroid_tip[i].copy(),
        )


class SensorState:
    """One simulation's tactile sensor state: random generator, dead taxels, latency buffers."""

    __slots__ = ("dead", "history", "rng", "tangential_history")

    def __init__(self, sensor: TactileSensor) -> None:
        self.dead = np.zeros(sensor.shape, dtype=bool)
        self.history: deque[np.ndarray] = deque(maxlen=sensor.options.latency_steps + 1)
        self.tangential_history: deque[np.ndarray] = deque(maxlen=sensor.options.latency_steps + 1)
        self.rng = np.random.default_rng(0)

    def load(self, sensor: TactileSensor) -> None:
        sensor._dead, sensor._history, sensor._rng = self.dead, self.history, self.rng
        if hasattr(sensor, "_tangential_history"):
            sensor._tangential_history = self.tangential_history

    def save(self, sensor: TactileSensor) -> None:
        self.dead, self.history, self.rng = sensor._dead, sensor._history, sensor._rng
        self.tangential_history = getattr(sensor, "_tangential_history", self.tangential_history)


def fresh_buffers(sensor: TactileSensor) -> None:
    """Give the sensor new latency buffers (before a reset, so no simulation's buffer is cleared)."""
    sensor._history = deque(maxlen=sensor.options.latency_steps + 1)
    if hasattr(sensor, "_tangential_history"):
        sensor._tangential_history = deque(maxlen=sensor.options.latency_steps + 1)


class BatchTactile:
    """Vectorised :meth:`TactileSensor.read_slots` for N simulations sharing one pad layout.

    Args:
        sensor: the scalar sensor (its tables, pad axes and options are used; for the sensor model
            its per-episode state is swapped in per simulation).
        slots_per_finger: contact slots per fingertip sensor; width: values per slot.
    """

    def __init__(self, sensor: TactileSensor, slots_per_finger: int, width: int) -> None:
        self.sensor = sensor
        self.shape = sensor.shape
        self.n_slots, self.width = int(slots_per_finger), int(width)
        _, self.rows, self.cols = sensor.shape
        self.u_table = np.array(sensor._u_table)  # (T, rows + 2): weights, sum, centre-weighted sum
        self.v_table = np.array(sensor._v_table)
        self.x0, self.last, self.inv_h = sensor._table_x0, sensor._table_last, 1.0 / _TABLE_STEP
        self.axes = sensor._axes  # (F, 3, 3) rows: normal, e_u, e_v (fingertip frame)
        self.radius = sensor._radius  # (F,)
        self.k_r = np.array([r * sensor._inv_s for r in sensor._radius_list])  # per finger, as read_slots
        o = sensor.options
        self.full_scale_n, self.threshold_n = o.full_scale_n, o.contact_threshold_n
        #: the sensor model (noise, quantisation, dead taxels, latency) runs per simulation
        self.per_sim_model = bool(sensor._corrupts or o.latency_steps)
        #: the pads' tangential-force channel (``TactileSensor.read_tangential``)
        self.tangential = bool(getattr(sensor, "tangential", False))
        self._tangential_model = bool(o.noise_std_n > 0 or o.latency_steps)

    #: below this many simulations the scalar :meth:`TactileSensor.read_slots` runs per simulation
    #: (plain Python beats numpy's per-call overhead for a few simulations; the results are the same)
    scalar_below: int = 6

    def read_all(
        self,
        slots: np.ndarray,
        tip_xmat: np.ndarray,
        any_contact: np.ndarray,
        centroids: bool,
        states: list[SensorState] | None,
        active: np.ndarray | None = None,
    ) -> tuple[TactileBatch, np.ndarray | None]:
        """The taxel readings and (with the shear channel) the tangential forces of every simulation.

        Args: as :meth:`read`. Returns (readings, (n, n_fingers, 3) tangential forces or None).
        """
        n = slots.shape[0]
        if n < self.scalar_below:
            return self._read_scalar(slots, tip_xmat, any_contact, centroids, states, active)
        tb = self.read(slots, tip_xmat, any_contact, centroids, states, active=active)
        tangential = self.read_tangential(slots, tip_xmat, states, active=active) if self.tangential else None
        return tb, tangential

    def _read_scalar(self, slots, tip_xmat, any_contact, centroids, states, active):
        """Per simulation, the scalar sensor's own code (as ``DexHandEnv._update_contacts`` calls it)."""
        n = slots.shape[0]
        sensor = self.sensor
        out = TactileBatch.zeros(n, self.shape)
        tangential = np.zeros((n, self.shape[0], 3)) if self.tangential else None
        stride, width = self.n_slots * self.width, self.width
        for j in range(n):
            if active is not None and not active[j]:
                continue
            if states is not None:
                states[j].load(sensor)
            xmat = tip_xmat[j].tolist() if any_contact[j] else []
            frame, tangential_j = sensor.read_contacts(slots[j].ravel().tolist(), xmat, stride, width, centroids)
            out.set_row(j, frame)
            if tangential is not None:
                tangential[j] = tangential_j
            if states is not None:
                states[j].save(sensor)
        return out, tangential

    def read(
        self,
        slots: np.ndarray,
        tip_xmat: np.ndarray,
        any_contact: np.ndarray,
        centroids: bool,
        states: list[SensorState] | None,
        rows: np.ndarray | None = None,
        active: np.ndarray | None = None,
    ) -> TactileBatch:
        """The readings of the simulations ``rows`` (all if None).

        Args:
            slots: (n, n_fingers, n_slots, width) fingertip contact-sensor data of those simulations.
            tip_xmat: (n, n_fingers, 9) fingertip frame orientations (world).
            any_contact: (n,) whether any fingertip sensor found a contact (the scalar env reads the
                pads only then, and an all-zero reading otherwise).
            centroids: compute contact centroids (else zeros).
            states: per-simulation sensor states (all N), needed when the sensor model is on.
            rows: the simulation index of each of the n rows (for ``states``).
            active: (n,) the rows that stepped; the sensor model (which draws random numbers) runs
                only for those (the others are about to be reset and read zeros).
        """
        n = slots.shape[0]
        n_f, r_, c_ = self.shape
        out = TactileBatch.zeros(n, self.shape)
        found = slots[:, :, 0, 0].astype(np.int64)  # int(slots[base]): a count, stored as a float
        fn_all = slots[:, :, :, 1]
        s_range = np.arange(self.n_slots)
        used = (s_range[None, None, :] < np.minimum(found, self.n_slots)[:, :, None]) & (fn_all > 0.0)
        total = np.zeros((n, n_f))
        mom_u = np.zeros((n, n_f))
        mom_v = np.zeros((n, n_f))
        taxels = out.taxels
        if used.any():
            ni, fi, si = np.nonzero(used)  # ordered by simulation, finger, slot: the scalar loop order
            fn = fn_all[ni, fi, si]
            nrm = slots[ni, fi, si, 7:10]
            nx, ny, nz = nrm[:, 0], nrm[:, 1], nrm[:, 2]
            r = tip_xmat[ni, fi]
            # contact direction in the fingertip frame (R^T n), then in the pad's axes
            dx = r[:, 0] * nx + r[:, 3] * ny + r[:, 6] * nz
            dy = r[:, 1] * nx + r[:, 4] * ny + r[:, 7] * nz
            dz = r[:, 2] * nx + r[:, 5] * ny + r[:, 8] * nz
            a = self.axes[fi]
            c = a[:, 0, 0] * dx + a[:, 0, 1] * dy + a[:, 0, 2] * dz
            w0 = a[:, 1, 0] * dx + a[:, 1, 1] * dy + a[:, 1, 2] * dz
            w1 = a[:, 2, 0] * dx + a[:, 2, 1] * dy + a[:, 2, 2] * dz
            rho = np.sqrt(w0 * w0 + w1 * w1)
            k = self.k_r[fi] * py_acos(np.maximum(-1.0, np.minimum(1.0, c))) / np.maximum(rho, 1e-12)
            iu = np.clip(((w0 * k - self.x0) * self.inv_h + 0.5).astype(np.int64), 0, self.last)
            iv = np.clip(((w1 * k - self.x0) * self.inv_h + 0.5).astype(np.int64), 0, self.last)
            cu, cv = self.u_table[iu], self.v_table[iv]
            t_total = fn * cu[:, r_] * cv[:, c_]
            t_mu = fn * cu[:, r_ + 1] * cv[:, c_]
            t_mv = fn * cu[:, r_] * cv[:, c_ + 1]
            first = used & (np.cumsum(used, axis=2) == 1)
            is_first = first[ni, fi, si]
            for s in range(self.n_slots):  # accumulate slot by slot, as the scalar loop
                sel = si == s
                if not sel.any():
                    continue
                a_n, a_f = ni[sel], fi[sel]
                total[a_n, a_f] += t_total[sel]
                mom_u[a_n, a_f] += t_mu[sel]
                mom_v[a_n, a_f] += t_mv[sel]
                f_sel = sel & is_first
                if f_sel.any():
                    cu_w = cu[f_sel, :r_] * fn[f_sel][:, None]
                    taxels[ni[f_sel], fi[f_sel]] = cu_w[:, :, None] * cv[f_sel, None, :c_]
                x_sel = sel & ~is_first
                if x_sel.any():
                    outer = cu[x_sel, :r_, None] * cv[x_sel, None, :c_]
                    taxels[ni[x_sel], fi[x_sel]] += fn[x_sel][:, None, None] * outer
        out.total_n = total
        if self.per_sim_model:
            sensor = self.sensor
            for j in range(n):
                if active is not None and not active[j]:
                    continue
                st = states[int(rows[j]) if rows is not None else j]
                st.load(sensor)
                if any_contact[j]:
                    frame = sensor.read(taxels[j].copy(), summarise=centroids)
                else:
                    frame = sensor.read(np.zeros(self.shape), summarise=centroids)
                st.save(sensor)
                out.set_row(j, frame)
            return out
        full = self.full_scale_n
        saturated = (total.max(axis=1) > full) & (taxels.reshape(n, -1).max(axis=1) > full)
        contact = total > self.threshold_n
        out.in_contact = contact
        if centroids and contact.any():
            ci, cf = np.nonzero(contact)
            tot = total[ci, cf]
            u, v = mom_u[ci, cf] / tot, mom_v[ci, cf] / tot
            rho = np.sqrt(u * u + v * v)
            rad = self.radius[cf]
            ang = rho / rad
            cp = py_cos(ang)
            sp = py_sin(ang) / np.maximum(rho, 1e-12)
            ax = self.axes[cf]
            nrm, eu, ev = ax[:, 0], ax[:, 1], ax[:, 2]
            tip = np.empty((len(ci), 3))
            for k3 in range(3):
                tip[:, k3] = rad * (cp * nrm[:, k3] + sp * (u * eu[:, k3] + v * ev[:, k3]))
            out.centroid_uv[ci, cf, 0] = u
            out.centroid_uv[ci, cf, 1] = v
            out.centroid_tip[ci, cf] = tip
        if saturated.any():  # the scalar env summarises the clipped taxels of these: all of them at once
            rows_sat = np.nonzero(saturated)[0]
            clipped = np.minimum(taxels[rows_sat], full)
            total_s, contact_s, uv_s, tip_s = self.sensor.summarise_rows(clipped, centroids=centroids)
            taxels[rows_sat], out.total_n[rows_sat], out.in_contact[rows_sat] = clipped, total_s, contact_s
            out.centroid_uv[rows_sat], out.centroid_tip[rows_sat] = uv_s, tip_s
        return out

    def read_tangential(
        self,
        slots: np.ndarray,
        tip_xmat: np.ndarray,
        states: list[SensorState] | None,
        active: np.ndarray | None = None,
    ) -> np.ndarray:
        """(n, n_fingers, 3) tangential forces (N, fingertip frames): :meth:`TactileSensor.read_tangential`.

        Call after :meth:`read` for the same step (the sensor model draws its noise after the taxels').
        """
        n, n_f = slots.shape[0], self.shape[0]
        found = slots[:, :, 0, 0].astype(np.int64)
        n_read = np.minimum(found, self.n_slots)
        vx, vy, vz = np.zeros((n, n_f)), np.zeros((n, n_f)), np.zeros((n, n_f))
        for s in range(self.n_slots):
            sl = slots[:, :, s]
            use = (s < n_read) & ~(sl[..., 1] <= 0.0)
            if not use.any():
                continue
            f1, f2 = sl[..., 2], sl[..., 3]
            nx, ny, nz = sl[..., 7], sl[..., 8], sl[..., 9]
            ax, ay, az = sl[..., 10], sl[..., 11], sl[..., 12]
            bx, by, bz = ny * az - nz * ay, nz * ax - nx * az, nx * ay - ny * ax  # t2 = n x t1
            vx = np.where(use, vx + (f1 * ax + f2 * bx), vx)
            vy = np.where(use, vy + (f1 * ay + f2 * by), vy)
            vz = np.where(use, vz + (f1 * az + f2 * bz), vz)
        r = tip_xmat
        out = np.stack(
            [
                r[..., 0] * vx + r[..., 3] * vy + r[..., 6] * vz,
                r[..., 1] * vx + r[..., 4] * vy + r[..., 7] * vz,
                r[..., 2] * vx + r[..., 5] * vy + r[..., 8] * vz,
            ],
            axis=-1,
        )
        out = np.where((found > 0)[..., None], out, 0.0)
        if self._tangential_model:
            o = self.sensor.options
            for j in range(n):
                if active is not None and not active[j]:
                    continue
                st = states[j]
                t = out[j]
                if o.noise_std_n > 0:
                    t = t + st.rng.normal(0.0, o.noise_std_n, size=t.shape)
                if o.latency_steps:
                    st.tangential_history.append(t)
                    t = st.tangential_history[0].copy()
                out[j] = t
        return out
