"""Tests of the boundary-repulsion controller (paper Sec. II-E)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso
from torso_planner.workspace.workspace import Workspace
from torso_planner.workspace.boundaries import tau3_semicircles
from torso_planner.model.dynamics import TorsoDynamics
from torso_planner.errors import InvalidInputError

from torso_planner.control import CubicPotential, RepulsionController, RepulsionField, simulate
from torso_planner.control.law import damping_matrix
from torso_planner.control.repulsion import _FastArc, _FastLine, load_from_vector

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


def test_potential_beyond_the_boundary_keeps_the_cubic_up_to_the_cap():
    pot = CubicPotential(50.0, 0.1)
    assert pot.force_n(-0.05) == pytest.approx(50.0 * 1.5 ** 2)              # eq. (24) for d < 0
    assert pot.cap_force_n == pytest.approx(200.0)
    assert np.all(pot.force_n(np.array([-0.1, -0.2, -3.0])) == pytest.approx(200.0))
    assert np.all(pot.stiffness_n_m(np.array([-0.2, -3.0])) == 0.0)
    d = np.linspace(-0.3, 0.12, 85)
    h = 1e-6
    assert np.allclose(pot.force_n(d), -(pot.energy_j(d + h) - pot.energy_j(d - h)) / (2 * h), atol=1e-4)
    assert np.allclose([pot.force_stiffness(v) for v in d], np.column_stack([pot.force_n(d), pot.stiffness_n_m(d)]))
    push = np.array([0.0, 20.0, 50.0, 70.0])
    assert np.allclose(pot.force_n(pot.static_depth_m(push)), push)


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


def test_fast_implicit_load_boundaries_equal_the_feasibility_primitives(setup):
    _, _, field, _ = setup
    rng = np.random.default_rng(5)
    pts = rng.uniform(-0.7, 0.7, (200, 2))
    for ang in rng.uniform(-math.pi, math.pi, 12):
        n = np.array([math.sin(ang), math.cos(ang)])
        for name in ("tau3_min", "tau2_min", "tau2_max"):
            ref, fast = field.new_boundary(name, n), field._new_fast(name, n)
            assert [p.name for p in ref] == [p.name for p in fast]
            for a, b in zip(ref, fast):
                assert np.allclose(a.distance(pts), [b.distance_normal(*p)[0] for p in pts], atol=1e-12)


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
    for q_deg in ((-20.0, 95.0), (-53.7, 116.3), (-10.0, 90.0)):   # near / inside the moved tau3_min wedge
        q = np.radians(q_deg)
        p = torso.fk(q)
        rep = field.evaluate(q)
        term = next(t for t in rep.terms if t.name == "tau3_min")
        f_new = load.force_vector - 50.0 * np.asarray(term.normal)                       # eq. (18)
        new_load = load_from_vector(f_new)
        ws_new = Workspace(torso, new_load, LIMITS, Margins.none())
        arcs = [a for a in ws_new.tau3_arcs if a.name.startswith("tau3_min")]
        assert arcs, "boundary vanished"
        # d(F_new): distance to the nearer semicircle of the limit, negative iff the joint-space
        # torque inequality fails for F_new (independent oracle: eq. 5 with the new load)
        tau3_new = -(torso.jacobian(q).T @ f_new)[1]
        oracle = min(float(a.distance(p)) for a in arcs) * (1.0 if tau3_new >= LIMITS[1][0] else -1.0)
        assert term.distance_new_m == pytest.approx(oracle, abs=1e-12)
        assert term.distance_m == min(term.distance_f_m, term.distance_new_m)              # eq. (19)
        assert abs(term.distance_m) < 0.1                     # no spurious depth from the far semicircle
        total = np.sum([t.force_n for t in rep.terms], axis=0)
        assert np.allclose(rep.direction, total / np.linalg.norm(total))                   # eq. (21)
        assert rep.d_min_m == min(t.distance_m for t in rep.terms)                         # eq. (22)
        # eq. (23); a torque boundary's force saturates at f_max once crossed (module docstring)
        assert np.linalg.norm(rep.force_n) == pytest.approx(float(field.potential.force_n(max(rep.d_min_m, 0.0))))
        assert np.linalg.norm(rep.force_n) <= 50.0 + 1e-9


def test_field_has_one_term_per_torque_limit(setup):
    torso, load, field, _ = setup
    ref = {a.name for a in tau3_semicircles(torso, load, LIMITS[1])}
    assert ref == {"tau3_min+", "tau3_min-", "tau3_max+", "tau3_max-"}
    names = [t.name for t in field.evaluate(np.radians([-20.0, 95.0])).terms]
    assert [n for n in names if n.startswith("tau")] == ["tau2_min", "tau2_max", "tau3_min", "tau3_max"]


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


def test_closed_loop_without_external_force_comes_to_rest_inside(loop):
    """Released at rest 2 cm from the tau2 line (inside its moved, eq. 18 boundary), the field
    pushes the TCP away and the damping (eq. 17 plus the baseline c_0, law.py) brings it to rest.
    Proof of rest without simulating to t = inf: at the end the TCP is outside every field
    (d_min > d_start), where the closed loop is m a = -c_0 v exactly (lumped mass, exact gravity
    compensation), so it travels at most |v| m / c_0 more, and that stays outside every field."""
    torso, dyn, field, ws = loop
    ctl = RepulsionController(dyn, field, xi=0.3)
    q0 = np.array([0.0, *torso.ik(np.array([0.28, 0.42]))[0]])
    res = simulate(dyn, ctl, q0, 6.0)
    assert res.status == "ok"
    assert np.all(ws.valid(res.tcp_m[::10]))
    speed = np.hypot(*res.tcp_vel_m_s.T)
    assert speed[0] == 0.0 and speed.max() > 0.1                    # it did move
    assert speed[-1] < 0.02 * speed.max()
    remaining_m = speed[-1] * dyn.total_mass_kg / ctl.base_damping_n_s_m
    assert res.d_min_m[-1] - remaining_m > field.potential.d_start_m
    assert ws.clearance(res.tcp_m[-1]) > remaining_m


# A bounded push P at the TCP, from rest. The statement tested (and why these numbers):
# * statically, a kinematic boundary holds P at depth d*(P) = d_start (1 - sqrt(P / f_max))
#   (CubicPotential.static_depth_m): inside for P < f_max, 1.8 cm outside for P = 70 N;
# * dynamically the TCP overshoots d*: the push slides it along the field and other boundaries'
#   fields add up to f_max each, and the energy the 47.9 kg body gathers on the way is more than
#   the potential's barrier (V(0) = f_max d_start / 3 = 1.7 J). Measured worst case over these
#   starts (xi = 0.3, c_0 = 40 N s/m): 2.2 cm past arc 1 for P = 40 N pushed down into the
#   arc 1 / arc 2 corner. Stated bound: 3 cm for P <= 0.8 f_max from rest.
# * torque boundaries are not tested here: their force saturates at f_max (repulsion.py), so a
#   push above f_max crosses them by design (the actuator limit +-230 N m is the hard bound).
@pytest.mark.parametrize("start, push", [((-0.15, 0.42), (-40.0, 0.0)),      # backwards onto arc 6 / arc 1
                                         ((0.05, 0.35), (0.0, -40.0))])      # down into the arc 1 / arc 2 corner
def test_bounded_push_crosses_a_kinematic_boundary_by_at_most_3cm(loop, start, push):
    torso, dyn, field, _ = loop
    ctl = RepulsionController(dyn, field, xi=0.3)
    q0 = np.array([0.0, *torso.ik(np.array(start))[0]])
    res = simulate(dyn, ctl, q0, 2.5, external_force=lambda t, p, v: np.array(push))
    assert res.status == "ok"
    kin = [k for k in res.distances_m if k.startswith("arc")]
    worst = max(-res.distances_m[k].min() for k in kin)
    assert worst < 0.03, worst
    assert max(-res.distances_m[k][-1] for k in kin) < 0.0         # 40 N < f_max: it ends up inside


def test_push_above_f_max_is_held_at_the_static_depth(loop):
    """70 N straight onto the middle of arc 1 (q2 = -90 deg, q3 = 112 deg: no other boundary
    within d_start of the contact): the TCP comes to rest at d*(70 N) = -1.83 cm (oracle: eq. 24)."""
    torso, dyn, field, _ = loop
    q_contact = np.radians([-90.0, 112.0])
    p = torso.fk(q_contact)
    term = next(t for t in field.evaluate(q_contact + [0.0, 0.0]).terms if t.name.startswith("arc1"))
    inward = np.asarray(term.normal)
    start = p + 0.06 * inward
    ctl = RepulsionController(dyn, field, xi=0.6)
    q0 = np.array([0.0, *torso.ik(start)[0]])
    res = simulate(dyn, ctl, q0, 3.0, external_force=lambda t, x, v: -70.0 * inward)
    d_arc1 = next(v for k, v in res.distances_m.items() if k.startswith("arc1"))
    expected = float(field.potential.static_depth_m(70.0))
    assert expected == pytest.approx(-0.0183, abs=1e-4)
    # held there over the last 0.5 s (it may still slide slowly along the arc, not across it)
    assert np.all(np.abs(d_arc1[-500:] - expected) < 3e-3), d_arc1[-500:].min()


def test_higher_damping_dissipates_more_in_experiment_2():
    """Same torque profile, xi in {0, 0.3, 0.6}: the eq. (17) damping dissipates nothing at xi = 0
    and more with higher xi, its share of all dissipation (eq. 17 + baseline c_0) grows with xi, and
    the motion after the first pulse carries less kinetic energy. (The total is not monotone: at
    xi = 0 the torso moves faster, so the baseline dissipates more; measured over 5 s:
    10.3 / 10.0 / 9.8 J.)"""
    from torso_planner.control.experiments import run_exp2
    runs = {xi: run_exp2(xi, duration_s=3.5)[0] for xi in (0.0, 0.3, 0.6)}
    assert runs[0.0].dissipated_j == 0.0
    assert 0.0 < runs[0.3].dissipated_j < runs[0.6].dissipated_j
    share = {xi: r.dissipated_j / (r.dissipated_j + r.base_dissipated_j) for xi, r in runs.items()}
    assert share[0.0] < share[0.3] < share[0.6]
    ke = {xi: r.kinetic_energy_j[1000:].mean() for xi, r in runs.items()}
    assert ke[0.6] < ke[0.0]


def test_cli_registers_control_subcommand():
    import argparse
    from torso_planner.cli import control as cli_control
    parser = argparse.ArgumentParser()
    cli_control.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["control", "exp2", "--out", "/tmp/x"])
    assert args.experiment == "exp2" and callable(args.func)
