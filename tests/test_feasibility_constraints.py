"""Each constraint kind of ``torso_planner.workspace.constraints``, alone: one test on floats and arrays, its zero set, its columns.

Properties: (1) a constraint's per-point test gives the same answer on plain floats and on numpy
arrays (it is one function); (2) its test changes sign only within rounding of its
``zero_circles`` (the curves the segment checker and the cell table rely on); (3) the Workspace
is exactly the conjunction of its constraints, and its table columns are the constraints'
columns in order.
"""
from __future__ import annotations

import numpy as np
import pytest

from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso
from torso_planner.workspace.workspace import Workspace
from torso_planner.workspace.constraints import r2_within, sector_holds, tau2_holds, tau3_holds, too_close_xz
from torso_planner.workspace.constraints.base import circles_gap

CASES = {
    "lift10-defaults": lambda: Workspace(Torso.justin(), Load.lift(10.0)),
    "oblique-wide-margins": lambda: Workspace(Torso.justin(), Load(900.0, alpha_deg=60.0), ((-230, 200), (-150, 230)),
                                              Margins(0.5, 10.0, 5.0, 0.03, 10.0)),
    "unequal-none": lambda: Workspace(Torso("unequal", 0.35, 0.25, (-2.4, 3.5), (-1.2, 1.4), (0.1, 2.6), (-0.4, 2.2),
                                            ((-230, 230), (-230, 230)), (1.0, 1.0, 1.0)), Load(700.0, 100.0),
                                      margins=Margins.none()),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_per_point_tests_are_one_function_on_floats_and_arrays(name):
    ws = CASES[name]()
    rng = np.random.default_rng(1)
    pts = rng.uniform(-0.7, 0.7, (3000, 2))
    p = ws.elbow.at(pts[:, 0].copy(), pts[:, 1].copy())
    (e0x, e0z), (e1x, e1z) = ws.kinematic.q2.planes
    t2, t3 = ws.tau2, ws.tau3
    arrays = [r2_within(p.r2, ws.kinematic.q3.lo2, ws.kinematic.q3.hi2),
              sector_holds(p.ex, p.ez, e0x, e0z, e1x, e1z),
              tau2_holds(p.x, p.z, p.r, t2.fx, t2.fz, t2.rho_n, t2.lo_nm, t2.hi_nm),
              tau3_holds(p.r2, p.dx, p.dz, t3.fx, t3.fz, t3.lo_nm, t3.hi_nm)]
    for i in range(0, len(pts), 7):
        x, z, r2, ex, ez, dx, dz, r = (float(v[i]) for v in (p.x, p.z, p.r2, p.ex, p.ez, p.dx, p.dz, p.r))
        scalars = [r2_within(r2, ws.kinematic.q3.lo2, ws.kinematic.q3.hi2), sector_holds(ex, ez, e0x, e0z, e1x, e1z),
                   tau2_holds(x, z, r, t2.fx, t2.fz, t2.rho_n, t2.lo_nm, t2.hi_nm),
                   tau3_holds(r2, dx, dz, t3.fx, t3.fz, t3.lo_nm, t3.hi_nm)]
        assert scalars == [bool(a[i]) for a in arrays]
    if ws.kinematic.clearance is not None:
        close = ws.kinematic.too_close(pts)
        rows, d2 = ws.kinematic.clearance.rows_py, ws.kinematic.margin_m ** 2
        assert [too_close_xz(x, z, rows, d2) for x, z in pts.tolist()] == close.tolist()


@pytest.mark.parametrize("name", sorted(CASES))
def test_a_test_changes_sign_only_on_its_zero_circles(name):
    """Pairs of points 1e-4 m apart in the reach annulus (where the elbow is defined) whose answers
    differ lie within 1e-4 m (+ rounding) of the circles."""
    ws = CASES[name]()
    rng = np.random.default_rng(2)
    a = rng.uniform(-0.62, 0.62, (200_000, 2))
    step = 1e-4
    ang = rng.uniform(-np.pi, np.pi, len(a))
    b = a + step * np.column_stack([np.sin(ang), np.cos(ang)])
    r = np.hypot(a[:, 0], a[:, 1])
    keep = (r > abs(ws.torso.l2_m - ws.torso.l3_m) + 2 * step) & (r < ws.torso.l2_m + ws.torso.l3_m - 2 * step)
    a, b = a[keep], b[keep]
    pa, pb = (ws.elbow.at(v[:, 0].copy(), v[:, 1].copy()) for v in (a, b))
    kin = ws.kinematic
    checks = [(kin.q3.holds, kin.q3.zero_circles()), (kin.q2.holds, kin.q2.zero_circles() + ws.elbow.reach_circles()),
              (kin.q23.holds, kin.q23.zero_circles() + ws.elbow.reach_circles()),
              (ws.tau3.holds, ws.tau3.zero_circles() + ws.elbow.reach_circles())]
    if ws.q3_min is not None:
        checks.append((ws.q3_min.holds, ws.q3_min.zero_circles()))
    if kin.clearance is not None:
        checks.append((lambda p: ~kin.too_close(p), kin.clearance.zero_circles()))
    for holds, circles in checks:
        flip = np.flatnonzero(holds(pa) != holds(pb))
        assert flip.size > 0 or holds == ws.tau3.holds     # tau3 may never bind
        gap = circles_gap(a[flip, 0], a[flip, 1], circles)
        assert (gap <= step + 1e-9).all(), (holds, gap.max())


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_workspace_is_the_conjunction_of_its_constraints(name):
    ws = CASES[name]()
    pts = np.random.default_rng(3).uniform(-0.7, 0.7, (50_000, 2))
    p = ws.elbow.at(pts[:, 0].copy(), pts[:, 1].copy())
    conj = np.logical_and.reduce([c.holds(p) for c in ws.constraints]) & ~ws.kinematic.too_close(p)
    np.testing.assert_array_equal(ws.valid(pts), conj)
    assert ws.names == tuple(n for c in ws.constraints for n in c.names)
    table = ws.constraint_table(pts[:500])
    cols = np.concatenate([c.columns(ws.elbow.at(pts[:500, 0].copy(), pts[:500, 1].copy())) for c in ws.constraints])
    np.testing.assert_array_equal(table, cols.T)
    # each constraint's column is >= 0 exactly where its own test holds, off the boundary (in the
    # reach annulus: outside it the tau3 columns say "holds", where tau3 is undefined)
    r = np.hypot(pts[:500, 0], pts[:500, 1])
    annulus = (r > abs(ws.torso.l2_m - ws.torso.l3_m)) & (r < ws.torso.l2_m + ws.torso.l3_m)
    k = 0
    for c in ws.constraints:
        n = len(c.names)
        col = table[:, k:k + n].min(axis=1)
        ok = c.holds(ws.elbow.at(pts[:500, 0].copy(), pts[:500, 1].copy()))
        if c is ws.kinematic:
            ok &= ~ws.kinematic.too_close(pts[:500])
        far = (np.abs(col) > 1e-9) & annulus
        np.testing.assert_array_equal((col >= 0.0)[far], ok[far])
        k += n


def test_explain_asks_the_binding_constraint_for_its_message():
    ws = Workspace(Torso.justin(), Load.lift(40.0))
    assert ws.explain((0.351, 0.060)).message.startswith("tau2 = ")
    assert "from arc" in ws.explain((0.0, 0.595)).message or ws.explain((0.0, 0.595)).constraint.startswith("q3_min")
    ws0 = Workspace(Torso.justin(), Load.lift(10.0), margins=Margins(clearance_margin_m=0.0))
    v = ws0.explain((0.0, 0.5999))
    assert v.constraint == ws0.q3_min.names[0] and "singularity margin" in v.message and not v.valid
    tight = Workspace(Torso.justin(), Load.lift(10.0), ((-230, 230), (-20, 20)), Margins.none())
    assert tight.explain((0.3, 0.3)).constraint.startswith("tau3")


@pytest.mark.parametrize("name", sorted(CASES))
def test_constraint_methods_take_plain_point_arrays(name):
    ws = CASES[name]()
    pts = np.random.default_rng(4).uniform(-0.7, 0.7, (2000, 2))
    p = ws.elbow.at(pts[:, 0].copy(), pts[:, 1].copy())
    for c in ws.constraints:
        np.testing.assert_array_equal(c.holds(pts), c.holds(p))
        np.testing.assert_array_equal(c.columns(pts), c.columns(p))
    for sector in (ws.kinematic.q2, ws.kinematic.q23):
        np.testing.assert_array_equal(sector.holds(pts), sector.holds(p))
    np.testing.assert_array_equal(ws.kinematic.q3.holds(pts), ws.kinematic.q3.holds(p))


def test_the_segment_checker_lives_in_feasibility_and_keeps_its_old_name():
    import torso_planner.plan.motion_validator as mv
    from torso_planner.workspace.segments import SegmentChecker
    assert mv.SegmentChecker is SegmentChecker


def test_the_compiled_kernels_cache_key_covers_every_source_they_are_made_of():
    """An edit of any function the kernels compile must change their cache key (compiled.KERNEL_SOURCES)."""
    import inspect
    from pathlib import Path

    import torso_planner.workspace.compiled as compiled_mod
    import torso_planner.workspace.point_test as pt
    root = Path(compiled_mod.__file__).parent
    listed = {(root / s).resolve() for s in compiled_mod.KERNEL_SOURCES}
    used = {Path(inspect.getsourcefile(f)).resolve() for f in (pt.static_valid, pt.point_valid)}
    for name in pt.static_valid.__code__.co_names + pt.point_valid.__code__.co_names:
        f = pt.__dict__.get(name)
        if inspect.isfunction(f):
            used.add(Path(inspect.getsourcefile(f)).resolve())
            for inner in f.__code__.co_names:              # one level down (too_close_xz -> arc_too_close)
                g = f.__globals__.get(inner)
                if inspect.isfunction(g):
                    used.add(Path(inspect.getsourcefile(g)).resolve())
    assert used <= listed, used - listed


def test_arc_set_broadcast_and_arc_by_arc_agree_and_equal_arc_distance():
    import math

    from torso_planner.workspace.geometry import Arc
    from torso_planner.workspace.constraints import ArcSet
    import torso_planner.workspace.constraints.arc_distance as ad
    ws = CASES["oblique-wide-margins"]()
    arcs = ws.kinematic_arcs + ws.tau3_arcs + (
        Arc("wide", (0.1, -0.05), 0.2, -0.3, -0.3 + 1.5 * math.pi, True),       # span > pi: union of half-planes
        Arc("exactly-pi", (0.0, 0.1), 0.25, 0.2, 0.2 + math.pi, False),
        Arc("full", (-0.1, 0.0), 0.15, 0.0, 2.0 * math.pi, True))
    s = ArcSet(arcs)
    rng = np.random.default_rng(6)
    pts = np.concatenate([rng.uniform(-0.7, 0.7, (3000, 2)), np.concatenate([a.sample(50) for a in arcs])])
    x, z = pts[:, 0].copy(), pts[:, 1].copy()
    small = np.concatenate([s.distances(x[i:i + ad.SMALL_N], z[i:i + ad.SMALL_N]) for i in range(0, len(x), ad.SMALL_N)],
                           axis=1)
    big = s.distances(x, z)
    assert len(x) > ad.SMALL_N
    np.testing.assert_array_equal(small, big)
    ref = np.array([a.distance(pts) for a in arcs])
    np.testing.assert_allclose(big, ref, rtol=0.0, atol=1e-12)
