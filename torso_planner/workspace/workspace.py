"""The workspace of one load case: the paper's kinematic x dynamic workspace with margins (docs/model.md §1-2).

A ``Workspace`` composes the constraints of ``torso_planner.workspace.constraints`` -- the Table II region
(with the clearance margin), the singularity margin q3 >= q3_min, the tau2 belt and the tau3
semicircles, each with the margins' shifts -- and answers for batches of TCP points:

* ``valid``: the exact test. Its paths decide identically (tested): the compiled kernel
  (``torso_planner.workspace.compiled``, when numba is installed), else numpy in chunks
  (``valid_reference``, the reference implementation) with the cell table
  (``torso_planner.workspace.cell_table``) for big batches; a single point or a few take the per-point test
  (``point_test``), which is also ``valid_xz``, OMPL's per-state callback. A (2,) point or a
  C-contiguous (N, 2) float64 array goes to the compiled kernel as it is: the kernel checks the
  values (a NaN or inf sends the call to ``validate.as_points``, which raises), so a small call
  costs about a microsecond and a big batch no validation pass.
* ``constraint_table`` / ``clearance`` / ``binding``: signed distances per constraint (each
  constraint's ``columns``), their row minimum and argmin; with numba, compiled from
  ``point_columns`` (the same values bit for bit).
* ``explain``: the binding constraint in natural units (``torso_planner.workspace.explain``).

How the exact Cartesian test works (no trigonometry at run time): see ``constraints/elbow.py``
(the elbow of a TCP point) and each constraint's module. The joint-space truth
(``joint_truth.py``: IK + Table I + eq. 5) is a separate implementation used as the oracle in
tests and benchmarks.
"""
from __future__ import annotations

import math
import threading

import numpy as np

from torso_planner.workspace import cell_table as cell_policy, compiled, parallel
from torso_planner.workspace.cell_table import CellTable
from torso_planner.workspace.constraints import Elbow, KinematicRegion, Q3Min, Tau2Limit, Tau3Limit
from torso_planner.workspace.constraints.base import argmin_rows, min_rows
from torso_planner.workspace.explain import Verdict, explain
from torso_planner.workspace.geometry import Arc, Line
from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.workspace.point_columns import PointColumns
from torso_planner.workspace.point_test import PointTest
from torso_planner.model.torso import Torso
from torso_planner.validate import as_points, expect_type, torque_limits

__all__ = ["Workspace", "Verdict"]

SMALL_BATCH = 16
"""Without the compiled kernel, batches of at most this many points take the per-point test (numpy's
fixed cost of about 30 us per call is more than 16 pure-Python tests); with it, they take one kernel
call without the thread-pool bookkeeping."""
COMPILED_CHUNK_FACTOR = 8
"""The compiled kernel's thread tasks are this many numpy chunks long (it costs about 3-5 ns per
point, so a task of 8 x 16384 rows is about 0.5 ms)."""
_TABLE_LOCK = threading.Lock()   # module level, so that a Workspace stays picklable
_F64, _BOOL = np.dtype(np.float64), np.dtype(np.bool_)


def _plain(points) -> np.ndarray | None:
    """``points`` when the compiled kernels can take it as it is -- a C-contiguous float64 ndarray of
    shape (2,) or (N, 2) (they check the values: a NaN or inf makes them return False, and the caller
    then validates with ``as_points``, which raises) -- else None."""
    if type(points) is np.ndarray and points.dtype is _F64 and points.flags.c_contiguous:
        shape = points.shape
        if shape == (2,) or (len(shape) == 2 and shape[1] == 2):
            return points
    return None


def _run_rows(kern, arr: np.ndarray, dtype, width: int | None, cols: PointColumns) -> np.ndarray | None:
    """A compiled table kernel on C-contiguous float64 (n, 2) (or (2,)) points into a new (n,) array of
    ``dtype`` (or (n, width)), in chunks on the thread pool for big n; None if a coordinate is not finite."""
    n = arr.shape[0] if arr.ndim == 2 else 1
    out = np.empty((n, width) if width else n, dtype=dtype)
    if arr.ndim == 1 or n <= 2 * parallel.chunk_points():
        return out if kern(arr, out, cols.arcs, cols.tp) else None
    finite = []
    parallel.for_chunks(n, lambda i, j: finite.append(kern(arr[i:j], out[i:j], cols.arcs, cols.tp)))
    return out if all(finite) else None


class Workspace:
    """Valid set of TCP points for one torso, load case, torque limits and margins.

    Args:
        torso: the robot model.
        load: the load case at the TCP (eq. 4).
        tau_limits_nm: ((tau2_min, tau2_max), (tau3_min, tau3_max)) [N m]; default: the torso's.
        margins: safety margins; default ``Margins()`` (documented defaults); ``Margins.none()``
            gives exactly the paper's region.

    Methods take (N, 2) arrays of TCP points (x, z) [m] (or a single (2,) point) and return
    (N,) arrays (or a scalar). ``valid_joints`` takes (q2, q3) [rad].

    Attributes:
        constraints: the constraints in column order: ``kinematic`` (``KinematicRegion``),
            ``q3_min`` (``Q3Min``, or None without a singularity margin), ``tau2``
            (``Tau2Limit``), ``tau3`` (``Tau3Limit``).
        names: the ``constraint_table`` columns, in that order.
        kinematic_arcs, tau2_lines, tau3_arcs: the boundary primitives (plots, controller).
        rho_n: load-disc radius [N]. radius_band_m: (lo, hi) of |p| in the test [m].
        q3_min_radius_m: R(q3_min) [m] with a singularity margin, else None.
        elbow: the elbow construction shared by every test. point_test: the packed per-point test
            (``point_test.PointTest``; ``point_test.valid_xz`` is the pure-Python path).
    """

    def __init__(self, torso: Torso, load: Load, tau_limits_nm=None, margins: Margins | None = None):
        expect_type(torso, Torso, "torso")
        expect_type(load, Load, "load")
        if tau_limits_nm is None:
            tau_limits_nm = torso.tau_limits_nm
        lims = torque_limits(tau_limits_nm)
        margins = Margins() if margins is None else margins
        expect_type(margins, Margins, "margins", "Margins")
        self.torso, self.load, self.tau_limits_nm, self.margins = torso, load, lims, margins

        l3 = torso.l3_m
        self.rho_n = margins.force_radius_n(load)
        tm = margins.tau_margin_nm
        (t2lo, t2hi), (t3lo, t3hi) = lims
        b0, b1 = torso.q3_range_rad
        q3min = max(b0, margins.q3_min_rad)
        self.elbow = Elbow(torso.l2_m, l3)
        self.kinematic = KinematicRegion.of(torso, margins.clearance_margin_m)
        self.q3_min = Q3Min.of(torso, q3min) if q3min > b0 else None
        # effective torque bounds: headroom, plus the worst case over the load disc for tau3 (|J_2| = l3)
        self.tau2 = Tau2Limit(load, self.rho_n, t2lo + tm, t2hi - tm, lims[0], tm)
        self.tau3 = Tau3Limit(torso, load, self.rho_n, t3lo + tm + l3 * self.rho_n, t3hi - tm - l3 * self.rho_n,
                              lims[1], tm)
        self.constraints = tuple(c for c in (self.kinematic, self.q3_min, self.tau2, self.tau3) if c is not None)
        self.names: tuple[str, ...] = tuple(n for c in self.constraints for n in c.names)
        self.radius_band_m = (self.kinematic.q3.r_lo_m,
                              self.q3_min.r_hi_m if self.q3_min is not None else self.kinematic.q3.r_hi_m)

        # primitives (for clearance, plotting, the motion validator and the controller)
        self.kinematic_arcs: tuple[Arc, ...] = self.kinematic.arcs
        self.tau2_lines: tuple[Line, ...] = self.tau2.lines
        self.tau3_arcs: tuple[Arc, ...] = self.tau3.arcs
        self.q3_min_radius_m = self.q3_min.radius_m if self.q3_min is not None else None

        self.point_test = PointTest.of(self)
        self._p, self._rows = self.point_test.params_array, self.point_test.rows_array
        self._fast_xz = None          # the per-point test, bound on first use or now if compiled (not pickled)
        if compiled.loaded():
            self._fast_xz = compiled.point_function(self._p, self._rows)
        self._cells: CellTable | None = None
        self._cells_seen = 0
        self._columns: PointColumns | None = None     # the compiled table's parameters, packed on first use

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_fast_xz"] = None
        return state

    def __repr__(self) -> str:
        return (f"Workspace({self.torso.name}, {self.load.describe()}, tau_limits_nm={self.tau_limits_nm}, "
                f"margins={self.margins})")

    @property
    def tau2_bounds_nm(self) -> tuple[float, float]:
        """tau2 bounds after torque headroom, before the |p| rho disc shift [N m]."""
        return self.tau2.lo_nm, self.tau2.hi_nm

    @property
    def tau3_bounds_nm(self) -> tuple[float, float]:
        """tau3 bounds after headroom and the l3 rho disc shift [N m]."""
        return self.tau3.lo_nm, self.tau3.hi_nm

    # ------------------------------------------------------------ the exact test
    def _valid_chunk(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        """The numpy reference on (n,) coordinates [m]: every constraint's test, the clearance margin last."""
        p = self.elbow.at(x, z)
        ok = self.kinematic.holds(p)
        for c in self.constraints[1:]:
            ok &= c.holds(p)
        if self.kinematic.clearance is not None:
            idx = np.flatnonzero(ok)
            if idx.size:
                ok[idx[self.kinematic.clearance.too_close(x[idx], z[idx])]] = False
        return ok

    def _reference(self, arr: np.ndarray) -> np.ndarray:
        x, z = arr[:, 0], arr[:, 1]
        return parallel.map_chunks(arr.shape[0], lambda i, j: self._valid_chunk(x[i:j], z[i:j]), bool)

    def _valid_numpy(self, arr: np.ndarray) -> np.ndarray:
        """numpy path: the reference in chunks, the cell table for big batches once it pays off."""
        n = arr.shape[0]
        if n >= cell_policy.MIN_BATCH and cell_policy.SUPPORTED:
            if self._cells is None:
                self._cells_seen += n
                if self._cells_seen >= cell_policy.BUILD_AFTER_POINTS:
                    with _TABLE_LOCK:
                        if self._cells is None:
                            self._cells = CellTable.build(self)
            if self._cells is not None:
                return self._cells.valid(arr, self._reference)
        return self._reference(arr)

    def _valid_compiled(self, kern, arr: np.ndarray) -> np.ndarray | None:
        """The compiled kernel on C-contiguous float64 (n, 2) points, threaded in big chunks; None if a
        coordinate is not finite."""
        n = arr.shape[0]
        p, rows = self._p, self._rows
        out = np.empty(n, dtype=bool)
        chunk = COMPILED_CHUNK_FACTOR * parallel.chunk_points()
        if n <= 2 * chunk:
            return out if kern(arr, out, p, rows) else None
        finite = []
        parallel.for_chunks(n, lambda i, j: finite.append(kern(arr[i:j], out[i:j], p, rows)), chunk)
        return out if all(finite) else None

    # --------------------------------------------------------- public API
    def valid(self, points) -> np.ndarray | bool:
        """Validity of TCP points: (2,) -> bool, (N, 2) -> (N,) bool."""
        fns = compiled.active()
        if fns is not None:
            if type(points) is np.ndarray and points.dtype is _F64:   # as it is: no conversion, no validation pass
                shape = points.shape
                if shape == (2,):
                    x, z = points.tolist()
                    if math.isfinite(x) and math.isfinite(z):
                        return fns["point"](x, z, self._p, self._rows)
                elif len(shape) == 2 and shape[1] == 2 and points.flags.c_contiguous:
                    if shape[0] <= SMALL_BATCH:                         # one kernel call, which checks the values
                        out = np.empty(shape[0], _BOOL)
                        if fns["valid"](points, out, self._p, self._rows):
                            return out
                    else:
                        ok = self._valid_compiled(fns["valid"], points)
                        if ok is not None:
                            return ok
            arr, single = as_points(points)      # converts, checks; raises on NaN or inf
            ok = self._valid_compiled(fns["valid"], np.ascontiguousarray(arr))
            return bool(ok[0]) if single else ok
        if type(points) is np.ndarray and points.shape == (2,) and points.dtype == np.float64:
            x, z = float(points[0]), float(points[1])          # a single point: no array validation needed
            if math.isfinite(x) and math.isfinite(z):
                return self.valid_xz(x, z)
        arr, single = as_points(points)
        if single:
            return self.valid_xz(float(arr[0, 0]), float(arr[0, 1]))
        if arr.shape[0] <= SMALL_BATCH:
            f = self.point_test.valid_xz
            return np.array([f(x, z) for x, z in arr.tolist()], dtype=bool)
        return self._valid_numpy(arr)

    def valid_reference(self, points) -> np.ndarray | bool:
        """``valid`` by the pure-numpy reference implementation (chunked, no cell table, never compiled)."""
        arr, single = as_points(points)
        ok = self._reference(arr)
        return bool(ok[0]) if single else ok

    def valid_joints(self, q) -> np.ndarray | bool:
        """The same test on joint vectors (q2, q3) [rad]: Table I in joint space, then the TCP test."""
        arr, single = as_points(q, "q")
        q3min = self.q3_min.q3_min_rad if self.q3_min is not None else self.torso.q3_range_rad[0]
        ok = self.torso.within_joint_limits(arr, q3_min_rad=q3min) & self.valid(self.torso.fk(arr))
        return bool(ok[0]) if single else ok

    def valid_xz(self, x: float, z: float) -> bool:
        """Per-state test on plain floats [m] (the OMPL callback): the same decision as ``valid``.

        Compiled when numba is installed (about 0.3 us a call), else pure Python (about 1 us).
        """
        f = self._fast_xz
        if f is None:
            f = compiled.point_function(self._p, self._rows) if compiled.available() else self.point_test.valid_xz
            self._fast_xz = f
        return f(x, z)

    def torques(self, points) -> np.ndarray:
        """Static motor torques tau = -J^T F (eq. 5) at TCP points: (2,) -> (2,), (N, 2) -> (N, 2) [N m].

        NaN where the point is not reachable.
        """
        arr, single = as_points(points)
        q, reach = self.torso.ik(arr)
        j = self.torso.jacobian(np.nan_to_num(q))
        tau = -np.einsum("nij,i->nj", j, self.load.force_vector)
        tau[~reach] = np.nan
        return tau[0] if single else tau

    def _compiled_rows(self, kern, points, dtype, width: int | None = None) -> tuple[np.ndarray, bool]:
        """(``kern`` on every point -- (N,) of ``dtype``, or (N, width) --, was_single): a compiled table
        kernel (``compiled.kernel``) on the points as they are if it can take them, else validated first."""
        cols = self._columns
        if cols is None:
            cols = self._columns = PointColumns.of(self)
        arr = _plain(points)
        if arr is not None:
            out = _run_rows(kern, arr, dtype, width, cols)
            if out is not None:
                return out, arr.ndim == 1
        arr, single = as_points(points)               # raises on a NaN or inf
        return _run_rows(kern, np.ascontiguousarray(arr), dtype, width, cols), single

    def _table_chunk(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        """``constraint_table`` of points (x, z), each (n,), *transposed*: (K, n) [m], rows as ``names``."""
        p = self.elbow.at(x, z)
        return np.concatenate([c.columns(p) for c in self.constraints], axis=0)

    def constraint_table(self, points) -> np.ndarray:
        """Signed distance to each constraint's boundary, (N, K) [m], columns named by ``names``.

        Positive where the constraint holds (the sign is the constraint's own test in ``valid``,
        so a row is all >= 0 exactly where ``valid``, up to rounding on the boundaries).

        * Kinematic columns (Table II arcs): the exact distance to the arc minus the clearance
          margin. Inside the Table II region (Table I in joint space) every column is
          positive-signed; outside it, the column of the nearest arc is minus (its distance + the
          margin), which is minus (the exact distance to the region + the margin), and the
          other arcs' columns keep their distance minus the margin.
        * q3_min: R(q3_min) - |p|, exact.
        * tau2: the torque slack divided by |F| + rho, its Lipschitz constant: the exact
          distance to the line without a load disc, a lower bound of the distance otherwise.
        * tau3 (defined where the elbow exists, |l2 - l3| <= |p| <= l2 + l3, the reach
          annulus): where the limit holds or outside the annulus, the exact distance to its
          semicircles (+inf if the limit can never bind, eq. 10); where it is violated, minus the
          distance to the nearer of its semicircles and the annulus' circles (the boundary of the
          violated set), which is finite even where the limit can never hold.

        A violated column's magnitude is a lower bound of the distance to the valid set, and the
        row minimum is 1-Lipschitz: why the Table II and tau3 columns take these values outside
        (the sign of a single column may flip where its magnitude is not 0 -- between nearest
        arcs, or on the reach circles, where the Table II region is already violated -- but the
        minimum never jumps). -inf only for a tau2 limit without load and load disc
        (|F| + rho = 0: tau2 = 0 everywhere) that excludes 0: the valid set is then empty.
        Computed in chunks (memory O(chunk) beyond the (N, K) result), threaded for big N.
        """
        fns = compiled.active()
        if fns is not None:
            tab, _ = self._compiled_rows(fns["table"], points, float, len(self.names))
            return tab
        arr, _ = as_points(points)
        x, z = arr[:, 0], arr[:, 1]
        table = parallel.map_chunks(arr.shape[0], lambda i, j: self._table_chunk(x[i:j], z[i:j]).T, float,
                                    (len(self.names),))
        return np.ascontiguousarray(table)

    def clearance(self, points) -> np.ndarray | float:
        """Signed clearance [m]: (2,) -> float, (N, 2) -> (N,). Positive inside the valid set.

        The row minimum of ``constraint_table``. Inside: the distance to the nearest boundary of
        the valid set (exact for every boundary but the tau2 one with a load disc, where it is a
        lower bound). Outside: minus the largest per-constraint violation distance (a lower
        bound of the distance to the valid set; exact for the Table II region, the q3_min disc
        and, without load disc, the tau2 half-planes). Finite for every finite point (but for a
        tau2 limit that excludes the torque 0 of a zero load, -inf: the valid set is empty),
        1-Lipschitz, and its sign is ``valid`` off the boundary. Chunked and threaded like
        ``valid``: memory O(chunk) beyond the (N,) result.
        """
        fns = compiled.active()
        if fns is not None:
            c, single = self._compiled_rows(fns["clearance"], points, float)
            return float(c[0]) if single else c
        arr, single = as_points(points)
        x, z = arr[:, 0], arr[:, 1]
        c = parallel.map_chunks(arr.shape[0], lambda i, j: min_rows(self._table_chunk(x[i:j], z[i:j])), float)
        return float(c[0]) if single else c

    def binding(self, points):
        """Name of the binding constraint: the most violated one outside, the nearest one inside.

        (2,) -> str, (N, 2) -> (N,) array of str (the argmin of the ``constraint_table`` row;
        outside the Table II region a kinematic constraint is named by the nearest arc).
        Chunked and threaded like ``clearance``.
        """
        fns = compiled.active()
        if fns is not None:
            idx, single = self._compiled_rows(fns["binding"], points, np.int8)
        else:
            arr, single = as_points(points)
            x, z = arr[:, 0], arr[:, 1]
            idx = parallel.map_chunks(arr.shape[0], lambda i, j: argmin_rows(self._table_chunk(x[i:j], z[i:j])),
                                      np.int8)
        names = np.asarray(self.names, dtype=object)[idx]
        return str(names[0]) if single else names

    def explain(self, point) -> Verdict:
        """Binding constraint of one point with its amount in natural units (deg, N m, m)."""
        return explain(self, point)

    @property
    def cell_table_built(self) -> bool:
        """Whether this workspace's cell table exists (the numpy path builds it for big batches)."""
        return self._cells is not None

    def cell_table(self) -> CellTable:
        """The cell lookup table of this workspace (built on first call; the numpy path's prefilter)."""
        with _TABLE_LOCK:
            if self._cells is None:
                self._cells = CellTable.build(self)
        return self._cells
