"""``Workspace.clearance`` / ``binding`` / ``constraint_table`` on hostile input: far-away points,
big batches (chunked, bounded memory), loads whose tau3 limit can never bind or never hold.

Properties (see ``Workspace.constraint_table``): clearance is finite, 1-Lipschitz
(|c(p) - c(p')| <= |p - p'|), its sign is ``valid`` off the boundary, and outside the valid set
minus clearance is a lower bound of the distance to it.
"""
from __future__ import annotations

import math
import tracemalloc
from dataclasses import replace

import numpy as np
import pytest

from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso
from torso_planner.workspace.workspace import Workspace
from torso_planner.workspace import parallel

LIP_EPS_M = 1e-12


def _cases():
    justin = Torso.justin()
    unequal = replace(justin, name="unequal", l2_m=0.35, l3_m=0.25)
    return {
        "lift10-defaults": Workspace(justin, Load.lift(10.0)),                        # the reported case
        "550N-paper": Workspace(justin, Load(550.0), margins=Margins.none()),
        "800N-60deg-tau3-semicircles": Workspace(justin, Load(800.0, 60.0), ((-230, 230), (-230, 230)), Margins.none()),
        "tau3-never-holds": Workspace(justin, Load(550.0), ((-230, 230), (200, 300)), Margins.none()),
        "load-disc-clearance-q3min": Workspace(justin, Load(1000.0, 200.0), ((-230, 230), (-200, 180)),
                                               Margins(force_margin_n=60.0, clearance_margin_m=0.03, q3_min_deg=10.0)),
        "unequal-lift20": Workspace(unequal, Load.lift(20.0)),
        "no-load": Workspace(justin, Load(0.0), margins=Margins.none()),
    }


CASES = _cases()


def _hostile_points(rng, n):
    """Points near the workspace, at a few metres and at a km, in equal parts (n, 2) [m]."""
    near = rng.uniform(-0.7, 0.7, (n // 3, 2))
    mid = rng.uniform(-5.0, 5.0, (n // 3, 2))
    far = rng.uniform(-1e3, 1e3, (n - 2 * (n // 3), 2))
    return np.concatenate([near, mid, far])


def test_reported_points_are_finite():
    ws = CASES["lift10-defaults"]
    for p in [(1.0, 0.0), (0.0, 2.0), (-1.0, 0.0), (5.0, 5.0), (0.0, -3.0), (1e6, -1e6), (0.0, 0.0)]:
        c = ws.clearance(p)
        assert math.isfinite(c) and c < 0.0, (p, c)
        assert not ws.valid(p)
        assert np.isfinite(ws.constraint_table(p)).sum() >= len(ws.names) - 2   # tau3 never binds here: +inf
    # (1, 0) is 0.405 m outside the q3 >= 5 deg disc (radius 0.595 m) and 0.6 m past the tau2 line
    assert ws.clearance((1.0, 0.0)) < -0.4
    assert not ws.binding((1.0, 0.0)).startswith("tau3")   # tau3 cannot bind for 10 kg


@pytest.mark.parametrize("name", list(CASES))
def test_clearance_is_finite_1_lipschitz_and_signed_like_valid(name):
    ws = CASES[name]
    rng = np.random.default_rng(sum(map(ord, name)))
    p = _hostile_points(rng, 30000)
    scale = np.exp(rng.uniform(math.log(1e-7), math.log(50.0), (len(p), 1)))   # pairs from 0.1 um to 50 m apart
    q = p + scale * rng.normal(size=p.shape)
    cp, cq = ws.clearance(p), ws.clearance(q)
    assert np.isfinite(cp).all() and np.isfinite(cq).all()
    excess = np.abs(cp - cq) - np.hypot(*(p - q).T)
    assert excess.max() <= LIP_EPS_M * (1.0 + np.abs(p).max()), (excess.max(), p[np.argmax(excess)])
    for pts, c in ((p, cp), (q, cq)):
        off = np.abs(c) > 1e-9
        assert off.mean() > 0.99
        np.testing.assert_array_equal((c > 0.0)[off], ws.valid(pts)[off])


@pytest.mark.parametrize("name", ["lift10-defaults", "800N-60deg-tau3-semicircles", "load-disc-clearance-q3min"])
def test_clearance_bounds_the_distance_to_the_valid_set(name):
    """Outside, -clearance <= distance to the valid set; inside, clearance <= distance to the invalid set.

    The distances are to grid samples of each set (>= the true distance, so no tolerance is needed).
    """
    from scipy.spatial import cKDTree
    ws = CASES[name]
    g = np.linspace(-0.62, 0.62, 500)
    grid = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    ok = ws.valid(grid)
    assert ok.any()
    rng = np.random.default_rng(3)
    pts = np.concatenate([rng.uniform(-0.7, 0.7, (3000, 2)), rng.uniform(-3.0, 3.0, (1000, 2))])
    c = ws.clearance(pts)
    v = ws.valid(pts)
    d_valid, _ = cKDTree(grid[ok]).query(pts[~v])
    assert (-c[~v] <= d_valid + 1e-12).all()
    d_invalid, _ = cKDTree(grid[~ok]).query(pts[v])
    assert (c[v] <= d_invalid + 1e-12).all()


def test_no_load_tau2_band_without_zero_is_the_only_infinite_case():
    """F = 0 and no load disc: tau2 = 0 everywhere, a band excluding 0 leaves nothing valid (-inf)."""
    ws = Workspace(Torso.justin(), Load(0.0), ((5.0, 100.0), (-100.0, 100.0)), Margins.none())
    pts = np.array([[0.1, 0.4], [3.0, 0.0]])
    assert not ws.valid(pts).any()
    assert (ws.clearance(pts) == -np.inf).all()


@pytest.mark.parametrize("name", ["lift10-defaults", "load-disc-clearance-q3min", "unequal-lift20"])
def test_big_batches_are_chunked_and_agree_with_small_ones(name):
    ws = CASES[name]
    rng = np.random.default_rng(11)
    n = 3 * parallel.chunk_points() + 123                                 # threaded, ragged last chunk
    pts = _hostile_points(rng, n)
    c, b, t = ws.clearance(pts), ws.binding(pts), ws.constraint_table(pts)
    assert c.shape == (n,) and b.shape == (n,) and t.shape == (n, len(ws.names)) and t.flags.c_contiguous
    np.testing.assert_array_equal(c, t.min(axis=1))
    np.testing.assert_array_equal(b, np.asarray(ws.names, dtype=object)[t.argmin(axis=1)])
    k = rng.choice(n, 50, replace=False)
    for i in k:                                                # the single-point path
        assert ws.clearance(pts[i]) == c[i] and ws.binding(pts[i]) == b[i]
    np.testing.assert_array_equal(ws.constraint_table(pts[k]), t[k])


def test_clearance_and_binding_memory_is_bounded_by_a_chunk():
    """tracemalloc peak on 4e5 points: the (N,) result plus a few chunks, not O(N K) temporaries.

    The unchunked version peaked at about 120 MB here (300 MB per 1e6 points)."""
    ws = CASES["lift10-defaults"]
    n = 400_000
    pts = np.random.default_rng(5).uniform(-0.7, 0.7, (n, 2))
    ws.clearance(pts[:10]), ws.binding(pts[:10])               # warm-up: pool, imports
    for fn, result_bytes in ((ws.clearance, 8 * n), (ws.binding, 9 * n)):
        tracemalloc.start()
        try:
            fn(pts)
            peak = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
        chunk_bytes = 40 * parallel.chunk_points() * 8 * max(parallel.threads(), 1)   # ~40 (chunk,) float temporaries per thread
        assert peak < result_bytes + 2 * n + chunk_bytes, (fn.__name__, peak / 2**20)
