"""A dense CasADi ``conic`` solver evaluated through ``Function.buffer()`` on numpy arrays it owns.

An ordinary CasADi call converts every argument (~140 us here, design/MEASURED.md); a
``FunctionBuffer`` evaluates on caller-owned contiguous buffers with none of that. The buffer
must not outlive its Function (the process crashes), so both live in one object, together with
the numpy arrays bound to them.

Problem (CasADi's conic form)::

    min_x 1/2 x^T H x + g^T x   s.t.  lba <= A x <= uba,  lbx <= x <= ubx

Layout of the bound arrays: ``h`` (n, n) and ``a`` (n, m) are the *column-major* storage of
``H`` and ``A``, i.e. ``a[j, i] = A[i, j]`` (write ``A.T`` into ``a``).

Status without ``stats()``: the solver is created with ``error_on_fail=True``, so an evaluation
that does not end optimal raises ``RuntimeError`` (then, and only then, :meth:`status` reads the
plugin's statistics -- a dict conversion of ~25 us). A successful evaluation is followed by
:meth:`verify`, an SX function on the same buffers that returns ``A x`` and the primal violation.
"""

from __future__ import annotations

import time
from typing import Any

import casadi as ca
import numpy as np

#: DAQP exit flags (daqp/include/constants.h) -> status names
DAQP_STATUS = {
    1: "optimal",
    2: "soft_optimal",
    -1: "infeasible",
    -2: "cycling",
    -3: "unbounded",
    -4: "iteration_limit",
    -5: "nonconvex",
    -6: "overdetermined_initial_active_set",
}


class BufferedConic:
    """One dense QP/LP structure (n variables, m linear constraints), solved by a CasADi conic plugin.

    Args:
        n: number of variables.
        m: number of linear constraints (rows of A).
        plugin: CasADi conic plugin (``daqp`` is what dexgym uses, see :mod:`dexgym.grasp.force_optimizer`).
        options: plugin options (e.g. ``{"daqp": {"eps_prox": 1e-6}}``).
        a_pattern: optional (m, n) boolean mask of the entries of ``A`` that can be non-zero. The
            solver stays dense; :meth:`verify` only evaluates these entries (fewer operations), so
            entries outside the mask must stay zero.
    """

    def __init__(
        self,
        n: int,
        m: int,
        plugin: str = "daqp",
        options: dict[str, Any] | None = None,
        a_pattern: np.ndarray | None = None,
    ) -> None:
        self.n, self.m, self.plugin = n, m, plugin
        opts = {**(options or {}), "error_on_fail": True}
        self.function = ca.conic("grasp_qp", plugin, {"h": ca.Sparsity.dense(n, n), "a": ca.Sparsity.dense(m, n)}, opts)
        f = self.function
        self._buffer, self._evaluate = f.buffer()
        self.h = np.zeros((n, n))
        self.g = np.zeros(n)
        self.a = np.zeros((n, m))
        self.lba = np.zeros(m)
        self.uba = np.zeros(m)
        self.lbx = np.full(n, -np.inf)
        self.ubx = np.full(n, np.inf)
        self.x0 = np.zeros(n)
        self.lam_x0 = np.zeros(n)
        self.lam_a0 = np.zeros(m)
        for name in ("h", "g", "a", "lba", "uba", "lbx", "ubx", "x0", "lam_x0", "lam_a0"):
            arr = getattr(self, name)
            if arr.size != f.nnz_in(f.index_in(name)):
                raise RuntimeError(f"conic input {name}: {f.nnz_in(f.index_in(name))} nonzeros, buffer {arr.size}")
            self._buffer.set_arg(f.index_in(name), memoryview(arr.reshape(-1)))
        self.x = np.zeros(n)
        self.cost = np.zeros(1)
        self.lam_a = np.zeros(m)
        self.lam_x = np.zeros(n)
        for name in f.name_out():
            arr = getattr(self, name, None)
            if arr is None:
                arr = np.zeros(f.nnz_out(f.index_out(name)))
                setattr(self, name, arr)
            self._buffer.set_res(f.index_out(name), memoryview(arr.reshape(-1)))
        self._build_checker(a_pattern)

    def _build_checker(self, a_pattern: np.ndarray | None) -> None:
        """The SX check on the same buffers: ``z = A x`` and ``check = [violation, |x|_inf, probe]``.

        The violation is the largest ``max(lb - v, v - ub, 0)`` over rows and bounds, in the rows' own
        units (``fmax`` skips NaNs, hence the probe). The probe is 0 exactly when ``x`` and ``A x``
        are finite and no bound is NaN: a NaN or inf in a (patterned) entry of ``A`` reaches ``A x``.
        """
        n, m = self.n, self.m
        a_in, x = ca.SX.sym("a", m, n), ca.SX.sym("x", n)
        lba, uba = ca.SX.sym("lba", m), ca.SX.sym("uba", m)
        lbx, ubx = ca.SX.sym("lbx", n), ca.SX.sym("ubx", n)
        a = a_in
        if a_pattern is not None:
            rows, cols = np.nonzero(np.asarray(a_pattern, dtype=bool))
            a = ca.project(a_in, ca.Sparsity.triplet(m, n, rows.tolist(), cols.tolist()))
        z = ca.mtimes(a, x)
        viol = ca.mmax(ca.vertcat(0, lba - z, z - uba, lbx - x, x - ubx))
        # NaN/inf probe. SX folds x * 0 and x != x to 0 when the expression is built, so compare
        # with runtime constants instead: (sum x + sum z) * zero is NaN iff x or A x holds a NaN or
        # an inf; a bound may be infinite but not NaN, and (b <= inf) is 0 only for a NaN b.
        zero, inf = ca.SX.sym("zero"), ca.SX.sym("inf")
        bounds = ca.vertcat(lba, uba, lbx, ubx)
        nan_bounds = bounds.numel() - ca.sum1(bounds <= inf)
        probe = (ca.sum1(x) + ca.sum1(z)) * zero + nan_bounds
        self._check_function = ca.Function(
            "primal_check",
            [a_in, lba, uba, lbx, ubx, x, zero, inf],
            [z, ca.vertcat(viol, ca.norm_inf(x), probe)],
        )
        self._check_buffer, self._check_evaluate = self._check_function.buffer()
        self._constants = np.array([0.0, np.inf])
        args = (self.a, self.lba, self.uba, self.lbx, self.ubx, self.x, self._constants[:1], self._constants[1:])
        for i, arr in enumerate(args):
            self._check_buffer.set_arg(i, memoryview(arr.reshape(-1)))
        self.z = np.zeros(m)
        self.check = np.zeros(3)
        self._check_buffer.set_res(0, memoryview(self.z))
        self._check_buffer.set_res(1, memoryview(self.check))

    def solve(self) -> tuple[bool, float]:
        """Solve with the current contents of the bound arrays.

        Returns:
            ``(success, wall time of the call in s)``; ``success`` is the plugin's own verdict
            (for DAQP: exit flag ``EXIT_OPTIMAL``).
        """
        t0 = time.perf_counter()
        try:
            self._evaluate()
        except RuntimeError:
            return False, time.perf_counter() - t0
        return True, time.perf_counter() - t0

    def solve_certified(self, feas_tol: float) -> tuple[bool, str, float, float]:
        """:meth:`solve`, then :meth:`verify` on an optimal exit.

        Returns:
            ``(certified, status, violation, wall time in s)``: certified when the plugin exits optimal,
            ``x`` and ``A x`` are finite and every constraint holds within ``feas_tol * (1 + |x|_inf)``;
            ``status`` is ``"optimal"`` then, else why not (the plugin's status, or the violation).
        """
        success, elapsed = self.solve()
        if not success:
            return False, self.status(), np.inf, elapsed
        viol, x_max, nan_probe = self.verify()
        if nan_probe == 0.0 and viol <= feas_tol * (1.0 + x_max):
            return True, "optimal", float(viol), elapsed
        return False, f"optimal exit, but constraint violation {viol:.3g} above feas_tol", float(viol), elapsed

    def verify(self) -> np.ndarray:
        """Evaluate the primal check on the last result; fills ``self.z`` and returns ``self.check``."""
        self._check_evaluate()
        return self.check

    def stats(self) -> dict[str, Any]:
        """The plugin's statistics of the last solve (~25 us: call only when needed)."""
        return self._buffer.stats()

    def status(self) -> str:
        """Status of the last solve in the plugin's words, mapped to :data:`DAQP_STATUS` for DAQP."""
        st = self.stats()
        code = st.get("return_status")
        if self.plugin == "daqp" and isinstance(code, int | np.integer):
            return DAQP_STATUS.get(int(code), f"daqp_exit_{int(code)}")
        return "optimal" if st.get("success") else str(code)
