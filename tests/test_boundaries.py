"""The paper's boundaries as primitives: Table II arcs, eq. (8) lines, Table III semicircles.

Oracles: the paper's formulas (Table II, eq. 8, eq. 12-15, Table III) written out here, the
forward kinematics of points generated from joint values on each constraint, the torques of
eq. (5) from the Jacobian, and dense sampling for distances.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from torso_planner.workspace.geometry import Arc, Line
from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.workspace.workspace import Workspace
from torso_planner.workspace.boundaries import kinematic_arcs, tau2_lines, tau3_semicircles
from torso_planner.workspace.geometry import in_sector

D = math.radians
SQ2 = math.sqrt(2.0)


def table2(l2, l3):
    """Table II of the paper: arc number -> (centre, radius).

    Arc 2's radius is printed as sqrt(l2^2 + l3^2) - sqrt(2) l2 l3 in the paper; the law of
    cosines (|p| at q3 = 135 deg) gives sqrt(l2^2 + l3^2 - sqrt(2) l2 l3), used here (the printed
    form is a typesetting slip: for l2 = l3 = 0.3 m it would be 0.297 m instead of 0.2296 m).
    """
    return {1: ((-l2, 0.0), l3),
            2: ((0.0, 0.0), math.sqrt(l2 ** 2 + l3 ** 2 - SQ2 * l2 * l3)),
            3: ((l3 / SQ2, -l3 / SQ2), l2),
            4: ((l2, 0.0), l3),
            5: ((0.0, 0.0), l2 + l3),
            6: ((0.0, l3), l2)}


# joint values on each constraint of Table I, with the coupled range of the free joint [deg]
CONSTRAINT_EDGES = {
    1: lambda t: (np.full_like(t, -90.0), 90.0 + 45.0 * t),          # q2 = -90, q3 in [90, 135]
    2: lambda t: (-90.0 + 90.0 * t, np.full_like(t, 135.0)),         # q3 = 135, q2 in [-90, 0]
    3: lambda t: (90.0 * t, 135.0 - 90.0 * t),                       # q2 + q3 = 135, q2 in [0, 90]
    4: lambda t: (np.full_like(t, 90.0), 45.0 * t),                  # q2 = 90, q3 in [0, 45]
    5: lambda t: (90.0 * t, np.zeros_like(t)),                       # q3 = 0, q2 in [0, 90]
    6: lambda t: (-90.0 * t, 90.0 * t),                              # q2 + q3 = 0, q2 in [-90, 0]
}


def angle_in_span(arc: Arc, points, tol=1e-12):
    """Compass angle of points about the arc centre lies in [start, end] (mod 2 pi)."""
    v = np.asarray(points) - np.asarray(arc.center)
    t = np.arctan2(v[:, 0], v[:, 1])
    rel = np.mod(t - arc.theta_start_rad, 2 * math.pi)
    rel = np.where(rel > 2 * math.pi - tol, rel - 2 * math.pi, rel)
    return (rel >= -tol) & (rel <= arc.span_rad + tol)


def by_number(arcs):
    return {int(a.name.split(" ")[0][3:]): a for a in arcs}


# ----------------------------------------------------------------- Table II
@pytest.mark.parametrize("torso_name", ["justin", "unequal"])
def test_table2_centres_and_radii(torso_name, justin, unequal_torso):
    torso = justin if torso_name == "justin" else unequal_torso
    arcs = by_number(kinematic_arcs(torso))
    assert sorted(arcs) == [1, 2, 3, 4, 5, 6]
    for num, (centre, radius) in table2(torso.l2_m, torso.l3_m).items():
        assert np.allclose(arcs[num].center, centre, atol=1e-15), num
        assert math.isclose(arcs[num].radius_m, radius, rel_tol=1e-14), num
    # the Workspace exposes the same arcs
    ws = Workspace(torso, Load(550.0), margins=Margins.none())
    assert ws.kinematic_arcs == kinematic_arcs(torso)


@pytest.mark.parametrize("torso_name", ["justin", "unequal"])
def test_joint_values_on_each_constraint_lie_on_its_arc_within_the_span(torso_name, justin, unequal_torso):
    torso = justin if torso_name == "justin" else unequal_torso
    arcs = by_number(kinematic_arcs(torso))
    t = np.linspace(0.0, 1.0, 2001)
    for num, edge in CONSTRAINT_EDGES.items():
        q2, q3 = edge(t)
        q = np.radians(np.column_stack([q2, q3]))
        tol = 1e-9                                                  # really on the Table I boundary
        assert ((q2 >= -90 - tol) & (q2 <= 90 + tol) & (q3 >= np.maximum(0, -q2) - tol)
                & (q3 <= np.minimum(135, 135 - q2) + tol)).all()
        p = torso.fk(q)
        arc = arcs[num]
        assert arc.distance(p).max() < 1e-12, (num, arc.distance(p).max())
        assert angle_in_span(arc, p).all(), num
        # and the span is exactly the image of the coupled joint range: its ends are the edge's ends
        ends = arc.endpoints()
        got = torso.fk(q[[0, -1]])
        err = min(np.abs(ends - got).max(), np.abs(ends[::-1] - got).max())
        assert err < 1e-12, (num, ends, got)


def test_justin_arc_spans_in_degrees(justin):
    """Spans about each centre (compass angles), read off Fig. 3 / derived from Table I."""
    spans = {1: (0, 45), 2: (-22.5, 67.5), 3: (0, 90), 4: (90, 135), 5: (0, 90), 6: (-90, 0)}
    for num, arc in by_number(kinematic_arcs(justin)).items():
        assert np.allclose(np.degrees([arc.theta_start_rad, arc.theta_end_rad]), spans[num], atol=1e-12), num


def test_kinematic_arc_valid_sides_against_table1(justin, unequal_torso):
    """valid_inside of each arc: a point just inside / outside the circle mid-span vs Table I."""
    for torso in (justin, unequal_torso):
        for arc in kinematic_arcs(torso):
            tm = 0.5 * (arc.theta_start_rad + arc.theta_end_rad)
            pin = np.asarray(arc.center) + (arc.radius_m - 1e-6) * np.array([math.sin(tm), math.cos(tm)])
            pout = np.asarray(arc.center) + (arc.radius_m + 1e-6) * np.array([math.sin(tm), math.cos(tm)])
            q, reach = torso.ik(np.array([pin, pout]))
            ok = reach & torso.within_joint_limits(np.nan_to_num(q, nan=9.0))
            assert ok.tolist() == ([True, False] if arc.valid_inside else [False, True]), arc.name


# ------------------------------------------------------------------- eq. (8)
def test_tau2_lines_follow_eq8_and_are_parallel_to_the_load(justin):
    rng = np.random.default_rng(10)
    checked = 0
    for _ in range(30):
        load = Load(rng.uniform(50, 2000), rng.uniform(0, 360))
        lo, hi = -rng.uniform(10, 400), rng.uniform(10, 400)
        lines = {ln.name: ln for ln in tau2_lines(load, (lo, hi))}
        assert sorted(lines) == ["tau2_max", "tau2_min"]
        a, f = load.alpha_rad, load.force_n
        fvec = load.force_vector
        for name, lim in (("tau2_min", lo), ("tau2_max", hi)):
            ln = lines[name]
            assert abs(np.dot(ln.normal, fvec)) < 1e-9 * f            # parallel to F
            # points of the line satisfy eq. (8) with tau2 = the limit
            foot = np.asarray(ln.normal) * ln.offset_m
            d = np.array([-ln.normal[1], ln.normal[0]])
            p = foot + np.linspace(-0.6, 0.6, 101)[:, None] * d
            assert np.allclose(-p[:, 0] * math.sin(a) - p[:, 1] * math.cos(a), lim / f, atol=1e-12)
            # ... and the torque of eq. (5) is the limit where the line is reachable
            q, reach = justin.ik(p)
            tau2 = -np.einsum("ni,i->n", justin.jacobian(np.nan_to_num(q))[:, :, 0], fvec)
            if not reach.any():
                assert abs(ln.offset_m) > justin.l2_m + justin.l3_m - 1e-3
                continue
            checked += 1
            assert np.allclose(tau2[reach], lim, atol=1e-9)
            # valid side: just inside the belt the limit holds, just outside it fails
            pin, pout = p[reach] - 1e-6 * np.asarray(ln.normal), p[reach] + 1e-6 * np.asarray(ln.normal)
            for pts, holds in ((pin, True), (pout, False)):
                qq, _ = justin.ik(pts)
                t2 = -np.einsum("ni,i->n", justin.jacobian(qq)[:, :, 0], fvec)
                ok = (t2 >= lo) if name == "tau2_min" else (t2 <= hi)
                assert (ok == holds).all(), name
    assert checked >= 30
    assert tau2_lines(Load(0.0), (-1.0, 1.0)) == ()


# ------------------------------------------------------------------ Table III
TABLE3_INSIDE = {"tau3_min+": True, "tau3_min-": False, "tau3_max+": False, "tau3_max-": True}


def table3_centres(load, limits, l3):
    """eq. (12)-(15): name -> centre, for the limits where eq. (10) holds."""
    out = {}
    for label, lim in zip(("tau3_min", "tau3_max"), limits):
        k = -lim / (load.force_n * l3)
        if -1.0 <= k <= 1.0:
            for sign, tag in ((1, "+"), (-1, "-")):
                s = load.alpha_rad + sign * math.acos(k)
                out[label + tag] = (l3 * math.sin(s), l3 * math.cos(s))
    return out


def tau3_of(torso, load, points):
    q, reach = torso.ik(points)
    assert reach.all()
    return -np.einsum("ni,i->n", torso.jacobian(q)[:, :, 1], load.force_vector)


@pytest.mark.parametrize("torso_name", ["justin", "unequal"])
def test_table3_centres_equal_eq12_to_15(torso_name, justin, unequal_torso):
    torso = justin if torso_name == "justin" else unequal_torso
    rng = np.random.default_rng(11 if torso_name == "justin" else 12)
    seen = set()
    for _ in range(60):
        load = Load(rng.uniform(1.0, 2000.0), rng.uniform(0.0, 360.0))
        limits = (float(rng.uniform(-500, 100)), float(rng.uniform(-100, 500)))
        if limits[0] > limits[1]:
            limits = limits[::-1]
        arcs = {a.name: a for a in tau3_semicircles(torso, load, limits)}
        expect = table3_centres(load, limits, torso.l3_m)
        assert sorted(arcs) == sorted(expect)
        seen.add(len(arcs))
        for name, c in expect.items():
            arc = arcs[name]
            assert np.allclose(arc.center, c, atol=1e-14), name
            assert arc.radius_m == torso.l2_m                     # eq. (11)
            assert math.isclose(arc.span_rad, math.pi)             # semicircle (q3 in [0, pi])
            assert arc.valid_inside == TABLE3_INSIDE[name], name
        # the same arcs in a Workspace without margins
        ws = Workspace(torso, load, ((-1e4, 1e4), limits), Margins.none())
        assert ws.tau3_arcs == tuple(tau3_semicircles(torso, load, limits))
    assert seen == {0, 2, 4}                                       # the sample covers all cases of eq. (10)


def test_paper_remark_symmetric_limits_put_the_centres_on_the_tau2_lines(justin):
    rng = np.random.default_rng(13)
    for _ in range(20):
        load = Load(rng.uniform(800, 2000), rng.uniform(0, 360))
        t = rng.uniform(100, 230)
        ws = Workspace(justin, load, ((-t, t), (-t, t)), Margins.none())
        assert len(ws.tau3_arcs) == 4
        for arc in ws.tau3_arcs:
            d = min(abs(float(ln.signed_distance(np.asarray(arc.center)))) for ln in ws.tau2_lines)
            assert d < 1e-12, arc.name


def test_eq10_550n_at_90deg_and_230nm_has_no_tau3_boundaries(justin):
    """Fig. 4d: at 550 N, alpha = 90 deg, +-230 N m the tau3 constraints vanish."""
    load = Load(550.0, 90.0)
    ws = Workspace(justin, load, ((-230, 230), (-230, 230)), Margins.none())
    assert ws.tau3_arcs == ()
    assert 550.0 * justin.l3_m < 230.0
    # and indeed no reachable point needs more than F l3 = 165 N m at joint 3
    rng = np.random.default_rng(14)
    r = rng.uniform(0.0, 0.6, 20000)
    t = rng.uniform(-math.pi, math.pi, 20000)
    p = np.column_stack([r * np.sin(t), r * np.cos(t)])
    assert np.abs(ws.torques(p)[:, 1]).max() <= 165.0 + 1e-9
    # one limit outside eq. (10), the other inside: only that one's semicircles exist
    names = sorted(a.name for a in tau3_semicircles(justin, load, (-100.0, 300.0)))
    assert names == ["tau3_min+", "tau3_min-"]


@pytest.mark.parametrize("torso_name", ["justin", "unequal"])
def test_points_from_joint_values_lie_on_the_semicircles_at_the_limit_torque(torso_name, justin, unequal_torso):
    """q2 + q3 = alpha +- arccos(-tau3_lim / (F l3)) (eq. 9) with q3 in [0, pi] traces each semicircle."""
    torso = justin if torso_name == "justin" else unequal_torso
    rng = np.random.default_rng(15)
    for _ in range(20):
        load = Load(rng.uniform(1000.0, 2000.0), rng.uniform(0.0, 360.0))
        limits = (-float(rng.uniform(0, 200)), float(rng.uniform(0, 200)))
        for arc in tau3_semicircles(torso, load, limits):
            lim = limits[0] if arc.name.startswith("tau3_min") else limits[1]
            s = arc.theta_end_rad                                   # the centre's angle q2 + q3
            q3 = np.linspace(1e-3, math.pi - 1e-3, 500)
            q = np.column_stack([s - q3, q3])
            p = torso.fk(q)
            assert arc.distance(p).max() < 1e-12, arc.name
            assert angle_in_span(arc, p).all(), arc.name
            assert np.allclose(tau3_of(torso, load, p), lim, atol=1e-9), arc.name


@pytest.mark.parametrize("torso_name", ["justin", "unequal"])
def test_table3_valid_sides_against_joint_space_torques(torso_name, justin, unequal_torso):
    """Table III's inside/outside column, checked numerically with eq. (5) mid-span."""
    torso = justin if torso_name == "justin" else unequal_torso
    rng = np.random.default_rng(16)
    checked = {k: 0 for k in TABLE3_INSIDE}
    for _ in range(40):
        load = Load(rng.uniform(300.0, 2000.0), rng.uniform(0.0, 360.0))
        limits = (-float(rng.uniform(0, 300)), float(rng.uniform(0, 300)))
        for arc in tau3_semicircles(torso, load, limits):
            tm = 0.5 * (arc.theta_start_rad + arc.theta_end_rad)
            u = np.array([math.sin(tm), math.cos(tm)])
            c = np.asarray(arc.center)
            pts = np.array([c + (arc.radius_m - 1e-6) * u, c + (arc.radius_m + 1e-6) * u])
            tau3 = tau3_of(torso, load, pts)
            holds = tau3 >= limits[0] if arc.name.startswith("tau3_min") else tau3 <= limits[1]
            expect = [True, False] if TABLE3_INSIDE[arc.name] else [False, True]
            assert holds.tolist() == expect, (arc.name, tau3, limits)
            checked[arc.name] += 1
    assert min(checked.values()) >= 5


def test_tau3_arcs_with_margins_use_the_shifted_limits(justin):
    """With margins the semicircles are those of tau3_lim -+ (tau_margin + l3 rho)."""
    load = Load.lift(20.0)
    m = Margins(accel_margin_m_s2=1.0, force_margin_n=10.0, tau_margin_nm=5.0, clearance_margin_m=0.0, q3_min_deg=0.0)
    ws = Workspace(justin, Load(1500.0, 70.0, mass_kg=load.mass_kg), ((-230, 230), (-200, 210)), m)
    shift = 5.0 + justin.l3_m * (load.mass_kg * 1.0 + 10.0)
    assert math.isclose(ws.rho_n, load.mass_kg + 10.0)
    expect = tau3_semicircles(justin, ws.load, (-200 + shift, 210 - shift))
    assert ws.tau3_arcs == expect and len(expect) == 4


# ------------------------------------------------------------ primitives
def test_in_sector_matches_atan2():
    rng = np.random.default_rng(17)
    v = rng.normal(size=(20000, 2))
    t = np.arctan2(v[:, 0], v[:, 1])
    for start, span in ((0.3, 0.5), (-2.0, 3.0), (1.0, 4.5), (-3.0, 6.0), (2.5, math.pi)):
        rel = np.mod(t - start, 2 * math.pi)
        expect = rel <= span
        got = in_sector(v[:, 0], v[:, 1], start, start + span)
        # exclude angles within 1e-9 of the sector edges
        edge = (np.minimum(rel, 2 * math.pi - rel) < 1e-9) | (np.abs(rel - span) < 1e-9)
        assert (got == expect)[~edge].all(), (start, span)


def random_arcs(rng, n):
    out = []
    for i in range(n):
        start = rng.uniform(-math.pi, math.pi)
        span = rng.uniform(0.1, 2 * math.pi - 0.1)
        out.append(Arc(f"a{i}", tuple(rng.uniform(-0.3, 0.3, 2)), float(rng.uniform(0.1, 0.6)),
                       start, start + span, bool(rng.random() < 0.5)))
    return out


@pytest.mark.parametrize("source", ["table2", "tau3", "random"])
def test_arc_distance_is_exact_against_dense_sampling(source, justin):
    rng = np.random.default_rng(18)
    if source == "table2":
        arcs = list(kinematic_arcs(justin))
    elif source == "tau3":
        arcs = list(Workspace(justin, Load(1500.0, 60.0), margins=Margins.none()).tau3_arcs)
    else:
        arcs = random_arcs(rng, 6)
    pts = np.vstack([rng.uniform(-0.8, 0.8, (3000, 2)),
                     np.concatenate([a.sample(200) for a in arcs]) + rng.normal(0, 1e-3, (200 * len(arcs), 2))])
    for arc in arcs:
        n = max(2, int(arc.span_rad * arc.radius_m / 2e-5))       # sample spacing <= 2e-5 m
        tree = cKDTree(arc.sample(n))
        d_sampled, _ = tree.query(pts)
        spacing = arc.span_rad * arc.radius_m / (n - 1)
        d = arc.distance(pts)
        assert (d <= d_sampled + 1e-12).all(), arc.name          # samples lie on the arc
        assert (d_sampled - d <= 0.5 * spacing + 1e-12).all(), (arc.name, (d_sampled - d).max())
        sd = arc.signed_distance(pts)
        assert np.allclose(np.abs(sd), d)
        valid_side = (np.hypot(*(pts - np.asarray(arc.center)).T) <= arc.radius_m) == arc.valid_inside
        assert ((sd >= 0) == valid_side).all()


@pytest.mark.parametrize("source", ["table2", "tau3", "random"])
def test_arc_outward_normal_points_to_the_invalid_side(source, justin):
    """Stepping 1e-4 m along the outward normal lowers the signed distance by exactly 1e-4 m."""
    rng = np.random.default_rng(19)
    if source == "table2":
        arcs = list(kinematic_arcs(justin))
    elif source == "tau3":
        arcs = list(Workspace(justin, Load(1500.0, 60.0), margins=Margins.none()).tau3_arcs)
    else:
        arcs = random_arcs(rng, 6)
    for arc in arcs:
        pts = arc.sample(300) + rng.normal(0, 0.02, (300, 2))
        near = angle_in_span(arc, pts, tol=-1e-3)
        nrm = arc.outward_normal(pts[near])
        assert np.allclose(np.linalg.norm(nrm, axis=1), 1.0)
        step = arc.signed_distance(pts[near] + 1e-4 * nrm) - arc.signed_distance(pts[near])
        assert np.allclose(step, -1e-4, atol=1e-9), arc.name


def test_line_outward_normal_points_to_the_invalid_side():
    ln = Line("l", (1.0, 2.0), 0.3)
    p = np.random.default_rng(20).normal(size=(50, 2))
    step = ln.signed_distance(p + 1e-4 * ln.outward_normal(p)) - ln.signed_distance(p)
    assert np.allclose(step, -1e-4, atol=1e-12)


def test_line_signed_distance_and_clip():
    ln = Line("l", (3.0, 4.0), 1.0)
    assert np.allclose(ln.normal, (0.6, 0.8))
    pts = np.array([[0.0, 0.0], [0.6, 0.8], [1.2, 1.6]])
    assert np.allclose(ln.signed_distance(pts), [1.0, 0.0, -1.0])
    seg = ln.clip((-2, 2, -2, 2))
    assert seg.shape == (2, 2) and np.allclose(ln.signed_distance(seg), 0.0, atol=1e-12)
    assert ln.clip((5, 6, 5, 6)) is None


def test_arc_rejects_bad_parameters():
    from torso_planner.errors import InvalidInputError
    with pytest.raises(InvalidInputError, match="radius_m: must be > 0"):
        Arc("x", (0, 0), 0.0, 0.0, 1.0, True)
    with pytest.raises(InvalidInputError, match="span must be in"):
        Arc("x", (0, 0), 1.0, 1.0, 0.0, True)
    with pytest.raises(InvalidInputError, match="normal"):
        Line("x", (0.0, 0.0), 1.0)
