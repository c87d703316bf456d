"""The fast paths of ``Workspace.valid`` give exactly the answers of the plain test.

Paths under test: the numpy reference ``Workspace.valid_reference`` (one chunk, several chunks,
the thread pool), the compiled kernel (``torso_planner.workspace.compiled``, when numba is installed), the
per-point test for single points and small batches, the cell lookup table of the numpy path
(``torso_planner.workspace.cell_table``), the clearance-margin test (``KinematicRegion.too_close``) and the
per-state ``valid_xz``. Each test runs with both backends ("numpy" and "auto": compiled if
numba is installed).

Oracles, independent of ``workspace.py``'s arithmetic:
* ``joint_space_valid`` (trigonometric IK + Table I + eq. 5) for the torque and joint margins;
* the clearance margin via ``geometry.Arc.distance`` of the Table II arcs;
* a point counts as "near a boundary" (excused) when the joint-space test with every bound
  loosened by a tiny amount differs from the test with every bound tightened by it.
``torso_planner.workspace.parallel.configure`` sets small chunks and two threads, and the cell table's
policy constants are lowered, so that chunk boundaries, threads and the lookup table are
exercised on small inputs.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import torso_planner.workspace.cell_table as cells
from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso
from torso_planner.workspace.workspace import Workspace
from torso_planner.workspace import compiled, parallel
from torso_planner.workspace.joint_truth import joint_space_valid

TAU = ((-230.0, 230.0), (-230.0, 230.0))
EPS_Q_RAD = 1e-7      # joint-space slack of the "near a boundary" test (about 3e-8 m at 0.3 m)
EPS_TAU_NM = 1e-5
EPS_C3 = 1e-8         # slack of cos(q3) at the reach limits (about 1.5e-9 m at |p| = 0.6 m)
EPS_D_M = 1e-9


def fuzzy_truth(ws: Workspace, pts: np.ndarray, slack: float) -> np.ndarray:
    """Joint-space test with all bounds moved outward by ``slack`` units (negative: inward)."""
    t, m = ws.torso, ws.margins
    l2, l3 = t.l2_m, t.l3_m
    r2 = pts[:, 0] ** 2 + pts[:, 1] ** 2
    c3 = (r2 - l2 * l2 - l3 * l3) / (2.0 * l2 * l3)
    reach = (np.abs(c3) <= 1.0 + slack * EPS_C3) & (r2 > 0.0)    # reachability loosened too
    q3 = np.arccos(np.clip(c3, -1.0, 1.0))
    q2 = np.arctan2(pts[:, 0], pts[:, 1]) - np.arctan2(l3 * np.sin(q3), l2 + l3 * np.cos(q3))
    q = np.column_stack([np.where(q2 <= -np.pi, q2 + 2.0 * np.pi, q2), q3])
    q = np.where(reach[:, None], q, 0.0)
    (a0, a1), (b0, b1), (s0, s1) = t.q2_range_rad, t.q3_range_rad, t.q23_range_rad
    b0 = max(b0, m.q3_min_rad)
    e = slack * EPS_Q_RAD
    q2, q3 = q[:, 0], q[:, 1]
    ok = reach & (q2 >= a0 - e) & (q2 <= a1 + e) & (q3 >= b0 - e) & (q3 <= b1 + e)
    ok &= (q2 + q3 >= s0 - e) & (q2 + q3 <= s1 + e)
    j = t.jacobian(q)
    tau = -np.einsum("nij,i->nj", j, ws.load.force_vector)
    jn = np.linalg.norm(j, axis=1)
    rho, tm = m.force_radius_n(ws.load), m.tau_margin_nm
    for i, (lo, hi) in enumerate(ws.tau_limits_nm):
        et = slack * EPS_TAU_NM
        ok &= (tau[:, i] - rho * jn[:, i] >= lo + tm - et) & (tau[:, i] + rho * jn[:, i] <= hi - tm + et)
    return ok


def arc_distance(ws: Workspace, pts: np.ndarray) -> np.ndarray:
    """Distance to the nearest Table II arc via the primitives, (N,) [m]."""
    return np.min([a.distance(pts) for a in ws.kinematic_arcs], axis=0)


def reference(ws: Workspace, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(reference validity, excused) from the joint-space truth and Arc.distance."""
    truth = joint_space_valid(ws.torso, ws.load, ws.tau_limits_nm, ws.margins, pts)
    excused = fuzzy_truth(ws, pts, 1.0) != fuzzy_truth(ws, pts, -1.0)
    d = ws.margins.clearance_margin_m
    if d > 0.0:
        dist = arc_distance(ws, pts)
        truth &= dist >= d
        excused |= np.abs(dist - d) < EPS_D_M
    return truth, excused


def boundary_points(ws: Workspace, rng: np.random.Generator, per_curve: int = 400) -> np.ndarray:
    """Points on and just off every boundary curve (arcs, semicircles, lines, margin offsets)."""
    offsets = np.array([0.0, 1e-13, -1e-13, 1e-8, -1e-8, 1e-5, -1e-5, 3e-3, -3e-3])
    d = ws.margins.clearance_margin_m
    if d > 0.0:
        offsets = np.concatenate([offsets, d + offsets[:7], -d - offsets[:7]])
    out = []
    for arc in ws.kinematic_arcs + ws.tau3_arcs:
        th = rng.uniform(arc.theta_start_rad - 0.2, arc.theta_end_rad + 0.2, per_curve)
        rad = arc.radius_m + rng.choice(offsets, per_curve)
        c = np.asarray(arc.center)
        out.append(c + rad[:, None] * np.column_stack([np.sin(th), np.cos(th)]))
        out.append(arc.endpoints()[rng.integers(0, 2, per_curve)]
                   + rng.choice(offsets, (per_curve, 2)))
    if d > 0.0:                                            # rings about the arc ends (clearance)
        for arc in ws.kinematic_arcs:
            phi = rng.uniform(-math.pi, math.pi, per_curve)
            rad = d * rng.choice([0.3, 0.9, 1.0 - 1e-7, 1.0 + 1e-7, 1.1], per_curve)
            out.append(arc.endpoints()[rng.integers(0, 2, per_curve)]
                       + rad[:, None] * np.column_stack([np.sin(phi), np.cos(phi)]))
    for line in ws.tau2_lines:
        n = np.asarray(line.normal)
        s = rng.uniform(-0.7, 0.7, per_curve)
        foot = n * line.offset_m
        out.append(foot + s[:, None] * np.array([-n[1], n[0]]) + rng.choice(offsets, per_curve)[:, None] * n)
    if ws.q3_min_radius_m is not None:
        th = rng.uniform(-math.pi, math.pi, per_curve)
        rad = ws.q3_min_radius_m + rng.choice(offsets, per_curve)
        out.append(rad[:, None] * np.column_stack([np.sin(th), np.cos(th)]))
    return np.concatenate(out)


def mixed_points(ws: Workspace, rng: np.random.Generator, n_uniform: int) -> np.ndarray:
    pts = np.concatenate([rng.uniform(-0.65, 0.65, (n_uniform, 2)), boundary_points(ws, rng)])
    return pts[rng.permutation(len(pts))]


def check_against_reference(ws: Workspace, pts: np.ndarray, got: np.ndarray) -> None:
    truth, excused = reference(ws, pts)
    assert excused.mean() < 0.2, f"excused {excused.mean():.3f} of the points: the oracle is too loose"
    bad = np.flatnonzero((got != truth) & ~excused)
    assert bad.size == 0, f"{bad.size} mismatches for {ws!r}; first {pts[bad[0]].tolist()} got {got[bad[0]]}"


@pytest.fixture(params=["numpy", "auto"])
def backend(request):
    """Each test once on the numpy path and once on the default (compiled when numba is installed)."""
    with compiled.backend(request.param):
        yield request.param


@pytest.fixture
def small_chunks(monkeypatch, backend):
    """Chunks of 257 points, two threads, cell table off unless a test turns it on."""
    monkeypatch.setattr(cells, "BUILD_AFTER_POINTS", 1 << 62)
    with parallel.configure(chunk=257, n_threads=2):
        yield 257


def lut_on(monkeypatch) -> None:
    """The numpy path builds the cell table on its first batch."""
    monkeypatch.setattr(cells, "BUILD_AFTER_POINTS", 0)
    monkeypatch.setattr(cells, "MIN_BATCH", 1)


MARGIN_CASES = [
    pytest.param(Margins.none(), id="none"),
    pytest.param(Margins(), id="defaults"),
    pytest.param(Margins(clearance_margin_m=0.0), id="defaults-no-clearance"),
    pytest.param(Margins(0.5, 20.0, 5.0, 0.03, 12.0), id="large"),
]


@pytest.mark.parametrize("margins", MARGIN_CASES)
@pytest.mark.parametrize("n_of", [lambda c: 1, lambda c: 2, lambda c: 2 * c, lambda c: 2 * c + 1,
                                  lambda c: 7 * c + 3, lambda c: 40 * c + 11],
                         ids=["1", "2", "2chunk", "2chunk+1", "7chunks", "40chunks-threads"])
def test_chunked_paths_match_reference(small_chunks, margins, n_of):
    rng = np.random.default_rng(7)
    ws = Workspace(Torso.justin(), Load.lift(10.0), TAU, margins)
    pool = mixed_points(ws, rng, 4000)
    n = n_of(small_chunks)
    pts = pool[rng.integers(0, len(pool), n)]
    got = ws.valid(pts)
    assert got.shape == (n,) and got.dtype == bool
    with parallel.configure(chunk=1 << 20):
        one_pass = ws.valid_reference(pts)
    np.testing.assert_array_equal(got, one_pass)
    check_against_reference(ws, pts, got)
    assert ws.valid(pts[0]) == bool(got[0])


@pytest.mark.parametrize("margins", MARGIN_CASES)
def test_cell_table_matches_exact_path(small_chunks, monkeypatch, margins):
    rng = np.random.default_rng(11)
    ws = Workspace(Torso.justin(), Load.lift(10.0), TAU, margins)
    pts = mixed_points(ws, rng, 30_000)
    exact = ws.valid_reference(pts)
    table = ws.cell_table()
    fast = table.valid(pts, ws.valid_reference)
    np.testing.assert_array_equal(fast, exact)
    check_against_reference(ws, pts, fast)
    with compiled.backend("numpy"):                        # the numpy path of valid uses the table
        lut_on(monkeypatch)
        np.testing.assert_array_equal(Workspace(Torso.justin(), Load.lift(10.0), TAU, margins).valid(pts), exact)
    # cell edges and centres, where the index rounding and the purity bound are tightest
    edges = (np.arange(257) - table.offset) / table.scale
    g = np.stack(np.meshgrid(edges, edges), axis=-1).reshape(-1, 2)
    centres = g + 0.5 / table.scale
    for grid in (g, centres, g + rng.uniform(-1e-12, 1e-12, g.shape)):
        np.testing.assert_array_equal(table.valid(grid, ws.valid_reference), ws.valid_reference(grid))


def test_cell_table_is_mostly_pure_and_built_lazily(monkeypatch):
    ws = Workspace(Torso.justin(), Load.lift(10.0), TAU, Margins())
    pts = np.random.default_rng(0).uniform(-0.65, 0.65, (cells.MIN_BATCH, 2))
    with compiled.backend("numpy"):
        ws.valid(pts)
        assert not ws.cell_table_built                     # one small batch: no table yet
    table = ws.cell_table()
    assert table.states.shape == (cells.CELLS ** 2,)
    assert 0.0 < table.fraction_impure() < 0.1, table.fraction_impure()
    # the outer ring (where clipped far points land) is purely invalid
    grid = table.states.reshape(cells.CELLS, cells.CELLS)
    for ring in (grid[0], grid[-1], grid[:, 0], grid[:, -1]):
        assert np.all(ring == cells.INVALID)
    far = np.array([[1e6, 0.0], [-1e6, 3.0], [0.0, -50.0], [0.7, 0.7]])
    np.testing.assert_array_equal(table.valid(far, ws.valid_reference), [False] * 4)


@pytest.mark.parametrize("seed", range(8))
def test_random_cases_all_paths(small_chunks, monkeypatch, random_case, random_margins, seed):
    """Random loads, asymmetric limits, margins (half with clearance) and an unequal torso."""
    rng = np.random.default_rng(100 + seed)
    load, lims = random_case(rng)
    torso = Torso.justin() if seed % 2 else Torso("unequal", 0.35, 0.25, (-2.4, 3.5), (-1.2, 1.4),
                                                    (0.1, 2.6), (-0.4, 2.2), TAU, (1.0, 1.0, 1.0))
    margins = random_margins(rng, clearance_m=0.01 if seed % 4 < 2 else 0.0)
    ws = Workspace(torso, load, lims, margins)
    pts = mixed_points(ws, rng, 20_000)
    exact = ws.valid(pts)
    check_against_reference(ws, pts, exact)
    np.testing.assert_array_equal(ws.valid_reference(pts), exact)
    lut_on(monkeypatch)
    np.testing.assert_array_equal(ws.valid(pts), exact)
    np.testing.assert_array_equal(ws.cell_table().valid(pts, ws.valid_reference), exact)
    sub = pts[:: max(1, len(pts) // 3000)]
    np.testing.assert_array_equal([ws.valid_xz(float(x), float(z)) for x, z in sub], ws.valid(sub))
    for k in (1, 2, 5, 16, 17):                            # single points and small batches: the per-point path
        np.testing.assert_array_equal(ws.valid(sub[:k]), exact[:: max(1, len(pts) // 3000)][:k])


@pytest.mark.parametrize("margins", MARGIN_CASES)
def test_valid_xz_equals_valid(backend, margins):
    rng = np.random.default_rng(3)
    ws = Workspace(Torso.justin(), Load.lift(10.0), TAU, margins)
    pts = mixed_points(ws, rng, 3000)
    xz = np.array([ws.valid_xz(float(x), float(z)) for x, z in pts])
    np.testing.assert_array_equal(xz, ws.valid(pts))
    py = np.array([ws.point_test.valid_xz(float(x), float(z)) for x, z in pts])   # the pure-Python path
    np.testing.assert_array_equal(py, xz)
    assert all(type(ws.valid_xz(float(x), float(z))) is bool for x, z in pts[:50])


@pytest.mark.parametrize("margins", MARGIN_CASES)
def test_clearance_sign_equals_valid(margins):
    rng = np.random.default_rng(5)
    ws = Workspace(Torso.justin(), Load.lift(10.0), TAU, margins)
    pts = mixed_points(ws, rng, 5000)
    c = ws.clearance(pts)
    far = np.abs(c) >= 1e-9
    assert far.mean() > 0.8
    np.testing.assert_array_equal((c >= 0.0)[far], ws.valid(pts)[far])


def test_clearance_margin_removes_exactly_the_band():
    """With clearance d > 0 the valid set is the d = 0 set minus the points within d of an arc."""
    rng = np.random.default_rng(9)
    torso, load = Torso.justin(), Load.lift(10.0)
    base = Workspace(torso, load, TAU, Margins(clearance_margin_m=0.0))
    for d in (0.005, 0.05, 0.2):
        ws = Workspace(torso, load, TAU, Margins(clearance_margin_m=d))
        pts = mixed_points(ws, rng, 20_000)
        dist = arc_distance(ws, pts)
        keep = np.abs(dist - d) >= EPS_D_M
        np.testing.assert_array_equal(ws.valid(pts)[keep], (base.valid(pts) & (dist >= d))[keep])
        assert np.any(base.valid(pts) & (dist < d))           # the margin does remove points


@pytest.mark.parametrize("d", [0.005, 0.05, 0.4])
def test_too_close_equals_arc_distance_everywhere(d):
    """The clearance refinement alone, on all points (not only the otherwise valid ones)."""
    rng = np.random.default_rng(13)
    ws = Workspace(Torso.justin(), Load.lift(10.0), TAU, Margins(clearance_margin_m=d))
    pts = mixed_points(ws, rng, 20_000)
    dist = arc_distance(ws, pts)
    keep = np.abs(dist - d) >= EPS_D_M
    close = ws.kinematic.too_close(pts)
    np.testing.assert_array_equal(close[keep], (dist < d)[keep])
    assert close.any() and not close.all()


def test_workspace_with_cell_table_pickles():
    """Sweeps ship Workspaces to worker processes: a built table and the compiled path must not break pickling."""
    import pickle
    ws = Workspace(Torso.justin(), Load.lift(10.0), TAU, Margins())
    pts = np.random.default_rng(1).uniform(-0.65, 0.65, (5000, 2))
    before = ws.valid(pts)
    ws.valid_xz(0.1, 0.5)                                  # binds the per-point function
    table = ws.cell_table()
    clone = pickle.loads(pickle.dumps(ws))
    np.testing.assert_array_equal(clone.cell_table().states, table.states)
    np.testing.assert_array_equal(clone.cell_table().valid(pts, clone.valid_reference), before)
    np.testing.assert_array_equal(clone.valid(pts), before)
    assert clone.valid_xz(0.1, 0.5) == ws.valid_xz(0.1, 0.5)
