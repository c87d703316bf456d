"""torso_planner.verify.verify.verify_between_samples: torque and torque-rate bounds that hold between the 1 kHz
samples, sound against dense Pinocchio sampling, tight, and failing where the samples miss a violation."""
from __future__ import annotations

import numpy as np
import pytest

from torso_planner.model.torso import Torso
from torso_planner.retime import Trajectory
from torso_planner.verify.between import verify_between_samples
from torso_planner.verify.verify import verify

TORSO = Torso.justin()
RATE = 2000.0


def _dense(traj, models, rate_hz=50000.0):
    """Peak tau (per joint, both signs) and peak finite-difference rate at ``rate_hz``, Pinocchio."""
    t, q, qd, qdd = traj.sample_uniform(rate_hz)
    taus = [m.inverse_dynamics(q, qd, qdd)[:, 1:] for m in models]
    rate = max(float((np.abs(np.diff(tau, axis=0)) / np.diff(t)[:, None]).max()) for tau in taus)
    return taus, rate, q


def test_the_bounds_are_sound_and_tight_on_the_phases_of_a_lift(rate_limited_lift, phase_models):
    rob = rate_limited_lift.task.robustness()
    for ph in rate_limited_lift.phases:
        if ph.trajectory is None:
            continue
        models = phase_models(rate_limited_lift, ph)
        r = rate_limited_lift.task.robustness(ph.payload_kg)
        rep = verify_between_samples(ph.trajectory, TORSO, models, TORSO.tau_limits_nm, torque_rate_limit_nm_s=RATE,
                                     force_margin_n=r.force_margin_n, headroom_nm=r.headroom_nm)
        assert rep.ok, rep.violations[:3]
        taus, rate, q = _dense(ph.trajectory, models)
        # sound: the bound is at least what 50 kHz sampling finds; tight: within 0.5 %
        assert max(rep.peak_rate_bound_nm_s) >= rate
        assert max(rep.peak_rate_bound_nm_s) <= 1.005 * rate
        # the torque bound against the shrunk limits: never below what dense sampling finds
        shift = r.shift_nm(TORSO, q[:, 1:3])
        lim = np.asarray(TORSO.tau_limits_nm)
        dense_over = max(float(np.max(np.maximum(tau - (lim[:, 1] - shift), (lim[:, 0] + shift) - tau)))
                         for tau in taus)
        assert max(rep.tau_over_nm) >= dense_over - 1e-9
        assert max(rep.tau_over_nm) <= dense_over + 1.5          # the slack is about R h / 2 = 1 N m at most
    assert rob.payload_hi_kg > rob.payload_lo_kg                  # the lift phase covered an interval


def test_an_unsmoothed_law_has_an_unbounded_rate_but_its_torque_is_bounded(rate_limited_lift, phase_models):
    ph = next(p for p in rate_limited_lift.phases if p.name == "lift")
    base = ph.trajectory.base                                      # TOPP-RA's bang-bang law: torque steps
    models = phase_models(rate_limited_lift, ph)
    rep = verify_between_samples(base, TORSO, models, TORSO.tau_limits_nm, torque_rate_limit_nm_s=RATE)
    assert not rep.ok and {v.constraint for v in rep.violations} <= {"rate2", "rate3"}
    assert max(rep.peak_rate_bound_nm_s) > 1e6
    assert max(rep.tau_over_nm) < 0.0                              # the torques themselves stay inside


def _spiked(traj: Trajectory, t_mid: float, ds_frac: float = 5e-5, boost: float = 1.003):
    """``traj`` with a short burst of path acceleration and deceleration (a few tenths of a ms)
    inserted near ``t_mid``; returns (trajectory, burst start time, burst end time)."""
    k = int(np.searchsorted(traj.t_grid_s, t_mid))
    s_mid = 0.5 * (traj.grid_s[k - 1] + traj.grid_s[k])
    sd_mid = 0.5 * (traj.sd[k - 1] + traj.sd[k])
    ds = ds_frac * (traj.grid_s[-1] - traj.grid_s[0])
    grid = np.concatenate([traj.grid_s[:k], [s_mid - ds, s_mid, s_mid + ds], traj.grid_s[k:]])
    sd = np.concatenate([traj.sd[:k], [sd_mid, sd_mid * boost, sd_mid], traj.sd[k:]])
    out = Trajectory.from_grid(traj.path, grid, sd)
    return out, float(out.t_grid_s[k]), float(out.t_grid_s[k + 2])


def test_a_violation_between_the_samples_is_found(rate_limited_lift, phase_models):
    """A torque spike narrower than a sample interval: the samples pass, the bound does not, and dense
    sampling confirms the spike is real."""
    ph = next(p for p in rate_limited_lift.phases if p.name == "lift")
    models = phase_models(rate_limited_lift, ph)
    base = ph.trajectory.base
    # place the spike so that no 1 kHz sample of the spiked law falls inside it
    for t_mid in np.linspace(0.3, 0.7, 41) * base.duration_s:
        spiked, lo, hi = _spiked(base, t_mid)
        t = spiked.sample_uniform(1000.0)[0]
        inside = t[(t > lo - 1e-4) & (t < hi + 1e-4)]
        if inside.size == 0 and hi - lo < 0.8e-3:
            break
    else:
        pytest.fail("no placement of the spike between samples")
    t, q, qd, qdd = spiked.sample_uniform(1000.0)
    taus, _, _ = _dense(spiked, models, rate_hz=200000.0)
    sampled = max(float(np.abs(m.inverse_dynamics(q, qd, qdd)[:, 1:]).max()) for m in models)
    true_peak = max(float(np.abs(tau).max()) for tau in taus)
    assert true_peak > sampled + 5.0                              # the spike exists and the samples miss it
    limit = 0.5 * (sampled + true_peak)
    lims = ((-limit, limit), (-limit, limit))
    assert verify(t, q, qd, qdd, TORSO, models, lims).ok          # fine at every sample
    rep = verify_between_samples(spiked, TORSO, models, lims)
    assert not rep.ok
    bad = [v for v in rep.violations if v.constraint in ("tau2_between", "tau3_between")]
    assert bad and lo - 1e-9 <= bad[0].time_s <= hi
    # the unspiked law under the same limits is fine between samples too (no false alarm)
    assert verify_between_samples(base, TORSO, models, lims).ok


def test_a_failed_bound_fails_the_joined_report(rate_limited_lift, phase_models):
    from torso_planner.verify.report import with_between
    ph = next(p for p in rate_limited_lift.phases if p.name == "lift")
    models = phase_models(rate_limited_lift, ph)
    t, q, qd, qdd = ph.trajectory.sample_uniform(1000.0)
    rep = verify(t, q, qd, qdd, TORSO, models, TORSO.tau_limits_nm)
    assert rep.ok
    strict = verify_between_samples(ph.trajectory, TORSO, models, TORSO.tau_limits_nm, torque_rate_limit_nm_s=0.5 * RATE)
    joined = with_between(rep, strict)
    assert not joined.ok and joined.between is strict
    assert joined.violations and {v.constraint for v in joined.violations} <= {"rate2", "rate3"}
    assert "rate2" in joined.by_constraint and joined.total_violations == len(strict.violations)
    assert with_between(rep, verify_between_samples(ph.trajectory, TORSO, models, TORSO.tau_limits_nm,
                                                    torque_rate_limit_nm_s=RATE)).ok
