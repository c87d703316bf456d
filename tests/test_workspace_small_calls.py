"""The direct paths of ``Workspace`` that hand float64 arrays to the compiled kernels as they are.

``valid`` of a (2,) point or a C-contiguous (N, 2) float64 array, and ``clearance``, ``binding`` and
``constraint_table`` with numba, skip the validation pass: the kernels check the values themselves
(``compiled.kernel``). Properties under test, each against the numpy reference of the same
Workspace (``compiled.backend("numpy")`` / ``valid_reference``):

* the same booleans on random, boundary, huge and degenerate points, for every batch size from 0
  to 40 and on the thread pool, for random workspaces;
* the same clearance / binding / constraint table bit for bit (``point_columns``, also run in pure
  Python as a scalar reference);
* a NaN or inf anywhere -- in a (2,) point, a small array or a big threaded one -- is never
  answered: the caller gets the project's InvalidInputError naming ``points`` and the row;
* ``payload_capacity_kg`` (compiled loop) is bit-identical to its numpy loop;
* ``compiled.active()`` follows ``compiled.backend``; the feasibility thread pool works in a forked child.
"""
from __future__ import annotations

import multiprocessing as mp

import numpy as np
import pytest

from torso_planner.errors import InvalidInputError
from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso
from torso_planner.workspace import compiled, parallel
from torso_planner.workspace.capacity import payload_capacity_kg
from torso_planner.workspace.point_columns import PointColumns, point_columns
from torso_planner.workspace.workspace import Workspace

from conftest import _random_case, _random_margins
from test_workspace_speed_paths import boundary_points

needs_numba = pytest.mark.skipif(not compiled.available(), reason="numba is not installed")
TAU = ((-230.0, 230.0), (-230.0, 230.0))
UNEQUAL = Torso("unequal", 0.35, 0.25, (-2.4, 3.5), (-1.2, 1.4), (0.1, 2.6), (-0.4, 2.2), TAU, (1.0, 1.0, 1.0))


def _workspaces(seed: int, k: int) -> list[Workspace]:
    rng = np.random.default_rng(seed)
    out = [Workspace(Torso.justin(), Load.lift(10.0), TAU, Margins()),
           Workspace(Torso.justin(), Load.lift(10.0), TAU, Margins.none()),
           Workspace(Torso.justin(), Load(0.0), margins=Margins.none())]
    for i in range(k):
        load, lims = _random_case(rng)
        out.append(Workspace(UNEQUAL if i % 3 == 2 else Torso.justin(), load, lims,
                             _random_margins(rng, clearance_m=0.02 if i % 2 else 0.0)))
    return out


def _points(ws: Workspace, rng, n: int = 3000) -> np.ndarray:
    """Random, boundary (on and within 1e-13 .. 3e-3 m of every curve), far, huge and degenerate points."""
    pts = np.concatenate([rng.uniform(-0.7, 0.7, (n, 2)), boundary_points(ws, rng, 60), rng.uniform(-50, 50, (50, 2)),
                          np.zeros((3, 2)), [[1e200, -1e200], [-1e300, 3.0], [1e-300, -1e-300], [0.0, 1e155],
                                             [np.finfo(float).max, 0.0], [5e-324, 0.6]]])
    return np.ascontiguousarray(pts[rng.permutation(len(pts))])


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=float).view(np.int64)


@needs_numba
def test_small_arrays_and_single_points_give_the_reference_booleans():
    rng = np.random.default_rng(11)
    mixed = 0
    for ws in _workspaces(11, 12):
        pts = _points(ws, rng)
        ref = ws.valid_reference(pts)
        mixed += 0.0 < ref.mean() < 1.0
        for k in list(range(0, 41)) + [100, 1000]:               # the per-point kernel, then the batch kernel
            i = int(rng.integers(0, len(pts) - k + 1))
            got = ws.valid(pts[i:i + k])
            assert got.dtype == bool and got.shape == (k,)
            np.testing.assert_array_equal(got, ref[i:i + k])
        for i in range(0, len(pts), 7):
            got = ws.valid(pts[i])
            assert type(got) is bool and got == ref[i], (pts[i].tolist(), ws)
            assert ws.valid(pts[i:i + 1])[0] == ref[i]
        np.testing.assert_array_equal(ws.valid(pts), ref)
        with parallel.configure(chunk=37, n_threads=2):        # many chunks on the thread pool
            np.testing.assert_array_equal(ws.valid(pts), ref)
    assert mixed >= 8


@pytest.mark.parametrize("backend", ["numpy", "auto"])
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_nan_or_inf_anywhere_raises_naming_the_argument_and_the_row(backend, bad):
    ws = Workspace(Torso.justin(), Load.lift(10.0), TAU, Margins())
    rng = np.random.default_rng(3)
    with compiled.backend(backend):
        for p in (np.array([bad, 0.3]), np.array([0.2, bad])):
            with pytest.raises(InvalidInputError, match=r"points.*NaN or inf"):
                ws.valid(p)
        for n, row in ((1, 0), (2, 1), (10, 7), (16, 15), (17, 16), (5000, 4321)):
            pts = rng.uniform(-0.6, 0.6, (n, 2))
            pts[row, row % 2] = bad
            for fn in (ws.valid, ws.clearance, ws.binding, ws.constraint_table):
                with pytest.raises(InvalidInputError, match=rf"points.*NaN or inf \(first at row {row}\b"):
                    fn(pts)
            with parallel.configure(chunk=64, n_threads=2):
                with pytest.raises(InvalidInputError, match=rf"first at row {row}\b"):
                    ws.valid(pts)


@needs_numba
def test_the_kernels_flag_every_non_finite_point_and_never_call_it_valid():
    ws = Workspace(Torso.justin(), Load.lift(10.0), TAU, Margins())
    kern = compiled.kernel("valid")
    inside = np.array([[0.05, 0.55]])
    assert ws.valid(inside)[0]
    for bad in ([np.nan, 0.55], [0.05, np.nan], [np.inf, 0.5], [0.05, -np.inf]):
        for n in (1, 3, 40):                                   # the per-point and the batch kernel
            pts = np.repeat(inside, n, axis=0)
            pts[n // 2] = bad
            out = np.ones(n, dtype=bool)
            assert kern(pts, out, ws._p, ws._rows) is False
            assert not out[n // 2]
    out = np.empty(40, dtype=bool)
    assert kern(np.repeat(inside, 40, axis=0), out, ws._p, ws._rows) is True and out.all()


@pytest.mark.parametrize("backend", ["numpy", "auto"])
def test_other_inputs_take_the_validating_path(backend):
    ws = Workspace(Torso.justin(), Load.lift(15.0), TAU, Margins(clearance_margin_m=0.01))
    rng = np.random.default_rng(8)
    pts = _points(ws, rng, 500)[:300]
    ref = ws.valid_reference(pts)
    with compiled.backend(backend):
        for k in (1, 2, 10, 16, 17, 300):
            np.testing.assert_array_equal(ws.valid(np.asfortranarray(pts[:k])), ref[:k])
            np.testing.assert_array_equal(ws.valid(pts[:k][::-1]), ref[:k][::-1])
            np.testing.assert_array_equal(ws.valid(pts[:k].tolist()), ref[:k])
            ro = pts[:k].copy()
            ro.setflags(write=False)
            np.testing.assert_array_equal(ws.valid(ro), ref[:k])
        assert ws.valid(pts[::2][3]) is bool(ref[6])                # a strided (2,) view
        ints = np.array([[0, 1], [1, 0]])
        np.testing.assert_array_equal(ws.valid(ints), ws.valid_reference(ints.astype(float)))
        for bad, match in ((np.zeros(3), r"got shape \(3,\)"), (np.zeros((4, 3)), r"got shape \(4, 3\)"),
                           (np.array([[True, False]]), "booleans"), (np.zeros((2, 2), dtype=complex), "complex"),
                           (np.zeros((1, 2, 2)), "shape")):
            with pytest.raises(InvalidInputError, match=match):
                ws.valid(bad)


@needs_numba
def test_compiled_clearance_binding_and_table_equal_the_numpy_reference_bit_for_bit():
    rng = np.random.default_rng(5)
    for ws in _workspaces(5, 12):
        pts = _points(ws, rng, 2000)
        with compiled.backend("numpy"):
            t_ref, c_ref, b_ref = ws.constraint_table(pts), ws.clearance(pts), ws.binding(pts)
        t, c, b = ws.constraint_table(pts), ws.clearance(pts), ws.binding(pts)
        assert t.shape == t_ref.shape == (len(pts), len(ws.names)) == (len(pts), PointColumns.of(ws).width)
        np.testing.assert_array_equal(_bits(t), _bits(t_ref))
        np.testing.assert_array_equal(_bits(c), _bits(c_ref))
        np.testing.assert_array_equal(b, b_ref)
        with parallel.configure(chunk=53, n_threads=2):
            np.testing.assert_array_equal(_bits(ws.clearance(pts)), _bits(c_ref))
            np.testing.assert_array_equal(ws.binding(pts), b_ref)
        for i in range(0, len(pts), 41):                           # single points: float and str
            got = ws.clearance(pts[i])
            assert type(got) is float and _bits(np.array([got]))[0] == _bits(c_ref[i:i + 1])[0]
            assert ws.binding(pts[i]) == b_ref[i]
            np.testing.assert_array_equal(_bits(ws.constraint_table(pts[i])), _bits(t_ref[i:i + 1]))


def test_point_columns_in_pure_python_is_the_numpy_row():
    rng = np.random.default_rng(9)
    for ws in _workspaces(9, 6):
        pts = _points(ws, rng, 150)[:200]
        with compiled.backend("numpy"):
            ref = ws.constraint_table(pts)
        cols = PointColumns.of(ws)
        for i, (x, z) in enumerate(pts.tolist()):
            row = point_columns(x, z, cols.arcs, cols.tp, [0.0] * cols.width)
            assert np.array_equal(_bits(np.array(row)), _bits(ref[i])), (x, z, row, ref[i].tolist())


@needs_numba
def test_compiled_payload_capacity_is_the_numpy_loop_bit_for_bit():
    rng = np.random.default_rng(4)
    pts = np.concatenate([rng.uniform(-0.7, 0.7, (4000, 2)), np.zeros((2, 2)), [[0.0, 0.6], [0.6, 0.0], [0.0, -0.6]],
                          rng.normal(0.0, 1e-9, (10, 2))])
    seen_inf = 0
    for torso in (Torso.justin(), UNEQUAL):
        for m in (Margins(), Margins.none(), Margins(accel_margin_m_s2=3.0, force_margin_n=20.0, tau_margin_nm=10.0)):
            for lim in (torso.tau_limits_nm, ((-140, 140), (-140, 140)), ((-300, 50), (-20, 260)), ((0.0, 0.0), (-1, 1))):
                got = payload_capacity_kg(torso, m, lim, pts)
                with compiled.backend("numpy"):
                    ref = payload_capacity_kg(torso, m, lim, pts)
                np.testing.assert_array_equal(_bits(got), _bits(ref))
                assert payload_capacity_kg(torso, m, lim, pts[7]) == ref[7]
                seen_inf += int(np.isposinf(ref).any()) + int(np.isneginf(ref).any())
    assert seen_inf >= 10                                          # both infinite cases are exercised


def test_active_follows_the_backend_switch():
    before = compiled.active()
    with compiled.backend("numpy"):
        assert compiled.active() is None
        with compiled.backend("auto"):
            assert (compiled.active() is None) == (not compiled.available())
        assert compiled.active() is None
    assert compiled.active() is before


def _big_batch_in_child(q) -> None:
    ws = Workspace(Torso.justin(), Load.lift(10.0), TAU, Margins())
    pts = np.random.default_rng(0).uniform(-0.6, 0.6, (20_000, 2))
    with parallel.configure(chunk=500, n_threads=2):
        q.put(bool((ws.valid(pts) == ws.valid_reference(pts)).all()))


def test_the_thread_pool_works_in_a_forked_child():
    ws = Workspace(Torso.justin(), Load.lift(10.0), TAU, Margins())
    with parallel.configure(chunk=500, n_threads=2):                # the parent's pool exists before the fork
        ws.clearance(np.zeros((5000, 2)))
    ctx = mp.get_context("fork")
    q = ctx.Queue()
    p = ctx.Process(target=_big_batch_in_child, args=(q,))
    p.start()
    p.join(60)
    assert p.exitcode == 0 and q.get(timeout=5) is True
