"""One step's fingertip forces, slip and tactile reading from the scene's contact sensors (the per-step hot path).

:class:`FingertipReader` parses the slots of the fingertip contact sensors and the finger net-force sensors that
:mod:`dexgym.scene` adds (``sensor_tip_contact``, ``sensor_nets``) and hands the touching slots to the pads'
sensor model (:meth:`dexgym.tactile.TactileSensor.read_contacts`). :class:`~dexgym.envs.base.DexHandEnv` owns one
and keeps what it returns as its step's bookkeeping; the native vector env reads the same quantities for N
simulations in numpy (:mod:`dexgym.vector.tactile`), in this code's floating-point operation order.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import mujoco
import numpy as np

from dexgym.scene import TIP_CONTACT_SLOTS, TIP_CONTACT_WIDTH, Scene
from dexgym.tactile import TactileFrame, TactileSensor


class FingertipReading(NamedTuple):
    """What the contact sensors say after one step."""

    fn_tip: list[float]  #: (n_fingers,) summed fingertip normal forces (N)
    #: (4, n_fingers) rows: fingertip normal force, tangential force, other-link force (N), slip speed (m/s)
    force_table: np.ndarray
    tactile_frame: TactileFrame  #: the pads' reading
    tangential: np.ndarray | None  #: (n_fingers, 3) the pads' tangential channel (fingertip frames, N); None if off


class FingertipReader:
    """Reads a scene's fingertip contact sensors and pads (see the module docstring).

    Args:
        scene: the compiled scene (sensor addresses, fingertip sites).
        tactile: the pads' sensor model.
    """

    def __init__(self, scene: Scene, tactile: TactileSensor) -> None:
        self.scene = scene
        self.tactile = tactile

    def read(self, data: mujoco.MjData, centroids: bool = True) -> FingertipReading:
        """The reading of ``data``'s current state; ``centroids``: compute the pads' contact centroids.

        Plain Python over the sensor slots: a handful of contacts per step, where numpy's per-call overhead would
        cost more than the arithmetic.
        """
        sc, d = self.scene, data
        n_f = sc.n_fingers
        slots = d.sensordata[sc.sensor_tip_contact].tolist()
        nets = d.sensordata[sc.sensor_nets].tolist()
        stride, width = TIP_CONTACT_SLOTS * TIP_CONTACT_WIDTH, TIP_CONTACT_WIDTH
        sqrt = math.sqrt
        fn_tip, ft, slip, link = [0.0] * n_f, [0.0] * n_f, [0.0] * n_f, [0.0] * n_f
        any_contact = False
        for f in range(n_f):
            b = f * stride
            found = int(slots[b])
            if found:
                any_contact = True
                for s_ in range(min(found, TIP_CONTACT_SLOTS)):
                    o = b + s_ * width
                    fn = slots[o + 1] if slots[o + 1] > 0.0 else 0.0
                    fn_tip[f] += fn
                    ft[f] += sqrt(slots[o + 2] ** 2 + slots[o + 3] ** 2)
                    slip[f] += fn * sqrt(slots[o + 14] ** 2 + slots[o + 15] ** 2)
                if fn_tip[f] > 0.0:
                    slip[f] /= fn_tip[f]
            n = f * 6  # (tip net force, whole-finger net force), world frame
            lx, ly, lz = nets[n + 3] - nets[n], nets[n + 4] - nets[n + 1], nets[n + 5] - nets[n + 2]
            link[f] = sqrt(lx * lx + ly * ly + lz * lz)
        force_table = np.array([fn_tip, ft, link, slip])
        tip_xmat = d.site_xmat[sc.tip_site].tolist() if any_contact else []
        frame, tangential = self.tactile.read_contacts(slots, tip_xmat, stride, width, centroids=centroids)
        return FingertipReading(fn_tip, force_table, frame, tangential)
