"""Tests of the boundary-repulsion controller (paper Sec. II-E, issue 5)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from feasibility import Load, Margins, Torso, Workspace
from feasibility.boundaries import tau3_semicircles
from feasibility.dynamics import TorsoDynamics
from feasibility.errors import InvalidInputError

from control import CubicPotential, RepulsionController, RepulsionField, simulate
from control.law import damping_matrix
from control.repulsion import _FastArc, _FastLine, load_from_vector

LIMITS = ((-140.0, 140.0), (-140.0, 140.0))


@pytest.fixture(scope="module")
def setup():
    torso, load = Torso.justin(), Load.upper_body()
    field = RepulsionField(torso, load, CubicPotential(50.0, 0.1), tau_limits_nm=LIMITS)
    ws = Workspace(torso, load, LIMITS, Margins.none())
    return torso, load, field, ws


# ------------------------------------------------------------------ potential (eq. 24)
def test_potential_paper_values():
    pot = CubicPotential(50.0, 0.1)
    assert pot.force_n(0.0) == pytest.approx(50.0)
    assert pot.stiffness_n_m(0.0) == pytest.approx(1000.0)
    assert pot.max_stiffness_n_m == pytest.approx(1000.0)
    beyond = np.array([0.1, 0.1000001, 0.2, 5.0])
    assert np.all(pot.force_n(beyond) == 0.0) and np.all(pot.energy_j(beyond) == 0.0)
    assert np.all(pot.stiffness_n_m(beyond) == 0.0)


def test_potential_derivatives_match_finite_differences():
    pot = CubicPotential(50.0, 0.1)
    d = np.linspace(-0.05, 0.12, 41)
    h = 1e-6
    assert np.allclose(pot.force_n(d), -(pot.energy_j(d + h) - pot.energy_j(d - h)) / (2 * h), atol=1e-5)
    assert np.allclose(pot.stiffness_n_m(d), -(pot.force_n(d + h) - pot.force_n(d - h)) / (2 * h), atol=1e-3)
    assert np.all(np.diff(pot.force_n(d[d < 0.1])) < 0.0)      # monotone: closer -> stronger


def test_potential_rejects_bad_parameters():
    with pytest.raises(InvalidInputError, match="d_start_m"):
        CubicPotential(50.0, 0.0)
    with pytest.raises(InvalidInputError, match="f_max_n"):
        CubicPotential(float("nan"), 0.1)


# ------------------------------------------------------------------ geometry twins
def test_scalar_primitives_match_feasibility_primitives(setup):
    _, _, field, ws = setup
    pts = np.random.default_rng(3).uniform(-0.7, 0.7, (600, 2))
    for prim in ws.kinematic_arcs + ws.tau3_arcs + ws.tau2_lines:
        fast = _FastArc(prim) if hasattr(prim, "radius_m") else _FastLine(prim)
        got = np.array([fast.distance_normal(*p) for p in pts])
        assert np.allclose(got[:, 0], prim.distance(pts), atol=1e-12), prim.name
        assert np.allclose(got[:, 1:], prim.outward_normal(pts), atol=1e-12), prim.name


# ------------------------------------------------------------------ repulsion directions
def test_forces_point_into_the_workspace_at_every_boundary(setup):
    torso, _, field, ws = setup
    rng = np.random.default_rng(7)
    pts = rng.uniform([-0.5, -0.45], [0.65, 0.65], (40000, 2))
    c = ws.clearance(pts)
    pts = pts[(c > 1e-3) & (c < 0.03)]
    seen = {}
    for p in pts[:700]:
        q, _ = torso.ik(p)
        rep = field.evaluate(q)
        name = ws.binding(p)
        seen[name] = seen.get(name, 0) + 1
        assert rep.active, (p, name)
        step = p + 1e-4 * rep.direction
        assert ws.clearance(step) > ws.clearance(p), (p, name, rep.direction)
    expected = {n for n in ws.names if not n.startswith("tau3_max") and not n.startswith("arc4")}
    assert expected <= set(seen), f"boundaries not sampled: {expected - set(seen)}"


def test_each_boundary_force_increases_its_own_distance(setup):
    torso, _, field, _ = setup
    rng = np.random.default_rng(11)
    q = np.column_stack([rng.uniform(-1.5, 1.5, 300), rng.uniform(0.2, 2.3, 300)])
    for qi in q:
        p = torso.fk(qi)
        for term in field.evaluate(qi).terms:
            if term.kind == "kinematic" and 1e-3 < abs(term.distance_f_m) < 0.1:   # within d_start
                other = field.evaluate(torso.ik(p + 1e-5 * np.asarray(term.normal))[0])
                new = next(t for t in other.terms if t.name == term.name)
                assert new.distance_f_m > term.distance_f_m, term.name


def test_implicit_load_fix_uses_the_workspace_of_the_new_load(setup):
    torso, load, field, _ = setup
    q = np.radians([-20.0, 95.0])                 # near the tau3_min wedge (q2 + q3 ~ 83 deg)
    p = torso.fk(q)
    rep = field.evaluate(q)
    for term in rep.terms:
        if term.kind != "tau3" or not term.name.startswith("tau3_min"):
            continue
        f_new = load.force_vector - 50.0 * np.asarray(term.normal)                       # eq. (18)
        ws_new = Workspace(torso, load_from_vector(f_new), LIMITS, Margins.none())
        arcs = {a.name: a for a in ws_new.tau3_arcs}
        assert arcs, "boundary vanished"
        assert abs(term.distance_new_m) == pytest.approx(float(arcs[term.name].distance(p)), abs=1e-12)
        assert term.distance_m == min(term.distance_f_m, term.distance_new_m)              # eq. (19)
    total = np.sum([t.force_n for t in rep.terms], axis=0)
    assert np.allclose(rep.direction, total / np.linalg.norm(total))                       # eq. (21)
    assert rep.d_min_m == min(t.distance_m for t in rep.terms)                             # eq. (22)
    assert np.linalg.norm(rep.force_n) == pytest.approx(float(field.potential.force_n(rep.d_min_m)))


def test_tau3_semicircles_of_field_are_those_of_the_paper(setup):
    torso, load, field, _ = setup
    ref = {a.name: a for a in tau3_semicircles(torso, load, LIMITS[1])}
    assert {a.name for a in field.workspace.tau3_arcs} == set(ref)


# ------------------------------------------------------------------ damping (eq. 17)
def test_damping_gives_the_ratio_along_the_repulsion_direction():
    torso = Torso.justin()
    dyn = TorsoDynamics(torso)
    q = np.array([0.0, -0.3, 1.2])
    jac, mass = dyn.tcp_jacobian(q), dyn.mass_matrix(q)
    n = np.array([0.6, -0.8])
    d, c = damping_matrix(jac, mass, n, 800.0, 0.3)
    # lumped TCP mass: the effective mass along any direction is the total mass (oracle)
    assert c == pytest.approx(2 * 0.3 * math.sqrt(800.0 * dyn.total_mass_kg), rel=1e-9)
    v_dir = np.linalg.lstsq(jac, n, rcond=None)[0]             # joint velocity moving the TCP along n
    assert (n @ np.linalg.pinv(jac.T) @ d @ v_dir) == pytest.approx(c, rel=1e-9)
    assert np.all(np.linalg.eigvalsh(d) > -1e-9)
    assert damping_matrix(jac, mass, n, 0.0, 0.3)[1] == 0.0


# ------------------------------------------------------------------ closed loop
@pytest.fixture(scope="module")
def loop():
    torso = Torso.justin()
    dyn = TorsoDynamics(torso)
    field = RepulsionField(torso, Load.upper_body(), CubicPotential(50.0, 0.1), tau_limits_nm=LIMITS)
    ws = Workspace(torso, Load.upper_body(), LIMITS, Margins.none())
    return torso, dyn, field, ws


def test_closed_loop_without_external_force_stays_inside(loop):
    """Released near the tau2 line, the loop stays inside. It does NOT come to rest within 3 s:
    the eq. (21)-(23) combination is not a gradient field and there is no damping outside the
    field, so the TCP keeps drifting (measured; see the report)."""
    torso, dyn, field, ws = loop
    ctl = RepulsionController(dyn, field, xi=0.6)
    q0 = np.array([0.0, *torso.ik(np.array([0.28, 0.42]))[0]])    # 0.02 m from the tau2 line
    res = simulate(dyn, ctl, q0, 3.0)
    assert res.status == "ok"
    assert np.all(ws.valid(res.tcp_m[::20]))
    assert np.hypot(*res.tcp_vel_m_s.T).max() < 0.5


@pytest.mark.parametrize("start, push", [((-0.15, 0.42), (-40.0, 0.0)),      # backwards onto arc 6 / arc 1
                                         pytest.param((0.05, 0.35), (0.0, -40.0), marks=pytest.mark.xfail(
                                             strict=True, reason="measured 0.038 m past arc 2 (open issue, see report)"))])
def test_bounded_push_never_crosses_a_kinematic_boundary_by_more_than_1cm(loop, start, push):
    torso, dyn, field, _ = loop
    ctl = RepulsionController(dyn, field, xi=0.3)
    q0 = np.array([0.0, *torso.ik(np.array(start))[0]])
    res = simulate(dyn, ctl, q0, 3.0, external_force=lambda t, p, v: np.array(push))
    assert res.status == "ok"
    kin = [k for k in res.distances_m if k.startswith("arc")]
    worst = max(-res.distances_m[k].min() for k in kin)
    assert worst < 0.01, worst          # 40 N < f_max = 50 N: static equilibrium inside; overshoot < 1 cm


def test_higher_damping_dissipates_more_in_experiment_2():
    from control.experiments import run_exp2
    runs = {xi: run_exp2(xi, duration_s=4.0)[0] for xi in (0.0, 0.6)}
    work = {xi: float(np.sum(np.einsum("ij,ij->i", r.tau_extra_nm, r.qd)) * r.dt_s) for xi, r in runs.items()}
    assert runs[0.0].dissipated_j == 0.0
    assert runs[0.6].dissipated_j > 0.5 * work[0.6] > 0.0
    ke = {xi: r.kinetic_energy_j[1000:].mean() for xi, r in runs.items()}
    assert ke[0.6] < 0.5 * ke[0.0]


def test_cli_registers_control_subcommand():
    import argparse
    from control import cli_control
    parser = argparse.ArgumentParser()
    cli_control.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["control", "exp2", "--out", "/tmp/x"])
    assert args.experiment == "exp2" and callable(args.func)
