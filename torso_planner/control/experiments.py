"""Experiments 1 and 2 of the paper (Sec. III) in simulation, with figures like Fig. 5-8 and metrics.

Setup (paper Sec. III-A): F_load = 470 N, alpha = 90 deg, torque limits +-140 N m for the
boundaries (the actuators saturate at Justin's +-230 N m, ``ACTUATOR_LIMITS_NM``), f_max = 50 N:
the robot ``justin-conservative`` (``DEFAULT_ROBOT``; any ``torso`` can be given: its geometry,
upper body and torque limits are used). The plant is ``TorsoDynamics`` (Justin: 47.9 kg lumped at
the TCP), the controller assumes the static load of the robot's upper body (Justin: 470 N).

* Experiment 1 (gravity compensation, xi = 0.3, d_start = 0.1 m): a scripted "hand-guiding"
  user. The hand is a spring-damper (``HandGuide``: 400 N/m, 80 N s/m, saturated at 45 N, a
  user who does not overpower the f_max = 50 N field) pulling the TCP toward a hand target that
  moves along waypoints *outside* the workspace: forward past the tau2 line, up past the
  stretched pose, back past arcs 6/1, down into the inner arc 2, forward-down through the tau3
  wedge, and back. Three runs: the paper's boundaries, the boundaries with ``MARGINS_DEMO``
  (load disc), and the paper's boundaries with a strong hand (70 N > f_max) that overpowers the
  saturated torque-boundary force (the bound of a push larger than f_max).
* Experiment 2 (d_start = 0.14 m, xi in {0, 0.3, 0.6}): the same fixed joint torque profile
  (``EXP2_PROFILE``) added to the controller for each damping ratio.

The controller has the baseline damping c_0 = 40 N s/m in every run (law.py); metrics report its
dissipation (``base_dissipated_j``) apart from the eq. (17) part (``dissipated_j``).

Durations are bounded: ``duration_s`` in (0, ``MAX_DURATION_S``] = (0, 600] s (checked before
anything runs; at 1 ms steps a run records about 0.3 kB per step). ``write_exp1`` / ``write_exp2``
take an optional ``progress`` callback, called with a ``RunProgress`` about every 10 % of each
simulated run (``run_exp1`` / ``run_exp2`` pass ``simulate``'s ``(t_s, duration_s)`` callback
through); the library does not print, ``torso control`` shows it on stderr.

Metrics (JSON): per boundary the maximum penetration [m] of the paper's boundaries (static load,
``Margins.none()``, the sign decided in joint space), and every excursion of the commanded tau2,
tau3 beyond +-140 N m (start, end, time outside, peak excess and its time; runs less than
``MERGE_GAP_S`` = 50 ms apart are one excursion). Experiment 1 is also run with the
controller's boundaries built with load-dependent ``torso_planner.Margins`` to show their effect.

The inputs are in ``torso_planner.control.experiment_setup``, the metrics in
``torso_planner.control.experiment_metrics``; this module runs the experiments and writes their files.
"""
from __future__ import annotations

import json
import logging
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso
from torso_planner.workspace.workspace import Workspace
from torso_planner.model.dynamics import TorsoDynamics
from torso_planner.errors import InvalidInputError
from torso_planner.plotting import pyplot, save_and_close

from torso_planner.control.experiment_metrics import summarize
from torso_planner.control.experiment_setup import (ACTUATOR_LIMITS_NM, DEFAULT_ROBOT, EXP1_START_DEG, EXP1_WAYPOINTS,
                                                    EXP2_PROFILE, MARGINS_DEMO, TAU_LIMITS_NM, HandGuide,
                                                    torque_profile)
from torso_planner.control.law import RepulsionController
from torso_planner.control.potential import CubicPotential
from torso_planner.control.repulsion import RepulsionField
from torso_planner.control.simulator import SimResult, simulate

log = logging.getLogger(__name__)

MAX_DURATION_S = 600.0
"""Longest simulated time of one experiment run [s] (10 min: 6e5 steps, ~0.2 GB of records per run)."""


def check_duration(duration_s) -> float:
    """``duration_s`` as a float in (0, MAX_DURATION_S] [s], or InvalidInputError (also for NaN, inf)."""
    try:
        v = float(duration_s)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError("duration_s", f"expected a number of seconds, got {duration_s!r}") from exc
    if not 0.0 < v <= MAX_DURATION_S:           # also rejects NaN
        raise InvalidInputError("duration_s", f"must be in (0, {MAX_DURATION_S:g}] s, got {v:g}")
    return v


@dataclass(frozen=True)
class RunProgress:
    """Where an experiment is: run ``index`` of ``total`` (``name``) has simulated ``t_s`` of ``duration_s``."""

    name: str
    index: int
    total: int
    t_s: float
    duration_s: float

    @property
    def fraction(self) -> float:
        """Share of the whole experiment (all runs) simulated so far, in [0, 1]."""
        return (self.index - 1 + self.t_s / self.duration_s) / self.total


def _check_progress(progress) -> None:
    if progress is not None and not callable(progress):
        raise InvalidInputError("progress", f"expected a callable taking a RunProgress, got {type(progress).__name__}")


def _run_progress(progress, name: str, index: int, total: int):
    """``simulate``'s ``(t_s, duration_s)`` callback for run ``index`` of ``total``, or None."""
    if progress is None:
        return None
    return lambda t_s, duration_s: progress(RunProgress(name, index, total, t_s, duration_s))


def _robot(torso) -> Torso:
    return Torso.load(DEFAULT_ROBOT if torso is None else torso)


# ---------------------------------------------------------------------- runs
def _setup(d_start_m: float, xi: float, margins: Margins | None, torso=None):
    torso = _robot(torso)
    load = Load.carried(torso)
    dyn = TorsoDynamics(torso)
    field = RepulsionField(torso, load, CubicPotential(50.0, d_start_m), tau_limits_nm=torso.tau_limits_nm,
                           margins=margins)
    return torso, load, dyn, RepulsionController(dyn, field, xi=xi)


def _simulate(d_start_m: float, xi: float, margins: Margins | None, torso, duration_s, dt_s: float, progress,
              **inputs) -> tuple[SimResult, dict]:
    """One run from the start pose of both experiments (``inputs``: ``simulate``'s external force or
    extra torque): (result, metrics)."""
    duration_s = check_duration(duration_s)
    torso, load, dyn, ctl = _setup(d_start_m, xi, margins, torso)
    q0 = np.array([0.0, *np.radians(EXP1_START_DEG)])
    res = simulate(dyn, ctl, q0, duration_s, dt_s=dt_s, actuator_limit_nm=ACTUATOR_LIMITS_NM, progress=progress,
                   **inputs)
    return res, dict(summarize(res, torso, load), setup=controller_setup(ctl, dt_s))


def controller_setup(ctl: RepulsionController, dt_s: float) -> dict:
    """The parameters of the controller that ran (for the metrics; read from the objects, not restated)."""
    pot, load = ctl.field.potential, ctl.field.load
    return {"F_load_n": load.force_n, "alpha_deg": load.alpha_deg, "tau_limits_nm": ctl.field.workspace.tau_limits_nm,
            "f_max_n": pot.f_max_n, "d_start_m": pot.d_start_m, "xi": ctl.xi,
            "base_damping_n_s_m": ctl.base_damping_n_s_m, "dt_s": dt_s}


def run_exp1(duration_s: float = 30.0, margins: Margins | None = None, xi: float = 0.3, dt_s: float = 1e-3,
             hand: HandGuide | None = None, progress=None, torso=None) -> tuple[SimResult, dict]:
    """Experiment 1: hand guiding in gravity-compensation mode. Returns (result, metrics).

    ``duration_s`` in (0, 600] s; ``progress``: ``simulate``'s ``(t_s, duration_s)`` callback;
    ``torso``: the robot (a ``Torso``, name or file; None: ``DEFAULT_ROBOT``).
    """
    return _simulate(0.1, xi, margins, torso, duration_s, dt_s, progress,
                     external_force=HandGuide() if hand is None else hand)


def run_exp2(xi: float, duration_s: float = 5.0, dt_s: float = 1e-3, progress=None,
             torso=None) -> tuple[SimResult, dict]:
    """Experiment 2: the fixed torque profile with d_start = 0.14 m and damping ratio ``xi``.

    ``duration_s`` in (0, 600] s; ``progress``: ``simulate``'s ``(t_s, duration_s)`` callback;
    ``torso``: the robot (None: ``DEFAULT_ROBOT``).
    """
    return _simulate(0.14, xi, None, torso, duration_s, dt_s, progress, extra_torque=torque_profile())


# ---------------------------------------------------------------------- figures
def _begin(out_dir, duration_s, progress, torso):
    """(duration [s], torso, output directory, pyplot) of ``write_exp*``, checked before anything runs."""
    duration_s = check_duration(duration_s)
    torso = _robot(torso)
    _check_progress(progress)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return duration_s, torso, out, pyplot()


def _workspace_axes(ax, torso: Torso, load: Load):
    ws = Workspace(torso, load, torso.tau_limits_nm, Margins.none())
    xs, zs = np.linspace(-0.65, 0.65, 400), np.linspace(-0.45, 0.75, 370)
    gx, gz = np.meshgrid(xs, zs)
    ok = ws.valid(np.column_stack([gx.ravel(), gz.ravel()])).reshape(gx.shape)
    ax.contourf(gx, gz, ok.astype(float), levels=[0.5, 1.5], colors=["#fff3b0"])
    kin_ok = Workspace(torso, Load(0.0), margins=Margins.none()).valid(np.column_stack([gx.ravel(), gz.ravel()]))
    ax.contour(gx, gz, kin_ok.reshape(gx.shape).astype(float), levels=[0.5], colors="0.4", linewidths=0.8)
    for arc in ws.kinematic_arcs:
        pts = arc.sample(80)
        ax.plot(pts[:, 0], pts[:, 1], color="k", lw=1.2)
    for arc in ws.tau3_arcs:
        pts = arc.sample(120)
        ax.plot(pts[:, 0], pts[:, 1], color="tab:red", lw=0.9, ls="--")
    for line in ws.tau2_lines:
        seg = line.clip((-0.65, 0.65, -0.45, 0.75))
        if seg is not None:
            ax.plot(seg[:, 0], seg[:, 1], color="tab:blue", lw=0.9, ls="--")
    ax.set_aspect("equal")
    ax.set_xlim(-0.65, 0.65)
    ax.set_ylim(-0.45, 0.8)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")


def _plot_time(axes, res: SimResult, label: str = "", color=None, limits=TAU_LIMITS_NM):
    t = res.t_s
    axes[0].plot(t, np.hypot(*res.f_rep_n.T), color=color, lw=1, label=f"|F_rep| {label}")
    axes[0].plot(t, np.hypot(*res.f_damp_n.T), color=color, lw=1, ls=":", label=f"|F_damp| {label}")
    axes[1].plot(t, res.active.astype(float), color=color, lw=1, label=label)
    for ax, j, nm in ((axes[2], 1, "tau2"), (axes[3], 2, "tau3")):
        ax.plot(t, res.tau_nm[:, j], color=color, lw=1, label=label)
        if limits:
            for lim in limits[j - 1]:
                ax.axhline(lim, color="r", lw=0.8, ls="--")
        ax.set_ylabel(f"{nm} [N m]")
    axes[0].set_ylabel("force [N]")
    axes[1].set_ylabel("active")
    axes[-1].set_xlabel("t [s]")


def write_exp1(out_dir, duration_s: float = 30.0, progress=None, torso=None) -> dict:
    """Run experiment 1 (paper boundaries and with ``MARGINS_DEMO``), write figures and metrics JSON.

    ``duration_s`` in (0, 600] s (InvalidInputError before anything runs or is written);
    ``progress``: optional callable taking a ``RunProgress``, about every 10 % of each of the three runs;
    ``torso``: the robot (None: ``DEFAULT_ROBOT``).
    """
    duration_s, torso, out, plt = _begin(out_dir, duration_s, progress, torso)
    load = Load.carried(torso)
    strong = HandGuide(f_max_n=70.0)
    kinds = {"paper": {}, "margins": {"margins": MARGINS_DEMO}, "strong_hand_70N": {"hand": strong}}
    runs = {name: run_exp1(duration_s, progress=_run_progress(progress, name, i, len(kinds)), torso=torso, **kw)
            for i, (name, kw) in enumerate(kinds.items(), 1)}
    hand = HandGuide()
    fig, axs = plt.subplots(1, 3, figsize=(18, 5.8))
    for ax, (name, (res, _)) in zip(axs, runs.items()):
        _workspace_axes(ax, torso, load)
        tgt = np.array([hand.target(t) for t in res.t_s[::50]])
        ax.plot(tgt[:, 0], tgt[:, 1], color="0.6", lw=0.8, ls=":", label="hand target")
        ax.plot(res.tcp_m[:, 0], res.tcp_m[:, 1], color="tab:green", lw=1.3, label="TCP")
        for i, tw in enumerate(w[0] for w in EXP1_WAYPOINTS[::2]):
            k = min(int(round(tw / res.dt_s)), len(res.t_s) - 1)
            ax.annotate(f"({i})", res.tcp_m[k], fontsize=8)
        ax.set_title(f"Exp. 1 ({name}): TCP path, {load.force_n:.0f} N, {torso.name}", fontsize=10)
        ax.legend(loc="lower left", fontsize=7)
    save_and_close(plt, fig, out / "exp1_path.png")
    fig, axes = plt.subplots(4, 1, figsize=(11, 10), sharex=True)
    for (name, (res, _)), color in zip(runs.items(), ("tab:blue", "tab:orange", "tab:green")):
        _plot_time(axes, res, name, color, torso.tau_limits_nm)
        axes[0].plot(res.t_s, np.hypot(*res.f_ext_n.T), color=color, lw=0.6, alpha=0.5, label=f"|F_user| {name}")
    axes[0].legend(fontsize=7, ncol=3)
    axes[3].legend(fontsize=7)
    fig.suptitle("Exp. 1: repulsive / damping / user forces, active state, tau2, tau3 (commanded)")
    save_and_close(plt, fig, out / "exp1_forces_torques.png")
    metrics = {"experiment": 1, "setup": {**next(iter(runs.values()))[1]["setup"],
                                          "hand": asdict(hand) | {"waypoints": None},
                                          "strong_hand_f_max_n": strong.f_max_n,
                                          "margins_demo": MARGINS_DEMO.as_dict(),
                                          "margins_demo_rho_n": MARGINS_DEMO.force_radius_n(load)},
               "runs": {name: m for name, (_, m) in runs.items()}}
    (out / "exp1_metrics.json").write_text(json.dumps(metrics, indent=2))
    return metrics


def write_exp2(out_dir, duration_s: float = 5.0, xis=(0.0, 0.3, 0.6), progress=None, torso=None) -> dict:
    """Run experiment 2 for each damping ratio, write figures and metrics JSON.

    ``duration_s`` in (0, 600] s (InvalidInputError before anything runs or is written);
    ``progress``: optional callable taking a ``RunProgress``, about every 10 % of each run (one per xi);
    ``torso``: the robot (None: ``DEFAULT_ROBOT``).
    """
    duration_s, torso, out, plt = _begin(out_dir, duration_s, progress, torso)
    load = Load.carried(torso)
    xis = tuple(xis)
    runs = {xi: run_exp2(xi, duration_s, progress=_run_progress(progress, f"xi={xi:g}", i, len(xis)), torso=torso)
            for i, xi in enumerate(xis, 1)}
    colors = ("tab:blue", "tab:orange", "tab:green", "tab:purple")
    fig, ax = plt.subplots(figsize=(7, 6))
    _workspace_axes(ax, torso, load)
    for (xi, (res, _)), c in zip(runs.items(), colors):
        ax.plot(res.tcp_m[:, 0], res.tcp_m[:, 1], color=c, lw=1.2, label=f"xi = {xi:g}")
    ax.legend(fontsize=8)
    ax.set_title("Exp. 2: TCP path, d_start = 0.14 m")
    save_and_close(plt, fig, out / "exp2_paths.png")
    fig, axes = plt.subplots(4, 1, figsize=(10, 9), sharex=True)
    for (xi, (res, _)), c in zip(runs.items(), colors):
        _plot_time(axes, res, f"xi={xi:g}", c, torso.tau_limits_nm)
    axes[0].legend(fontsize=7, ncol=3)
    fig.suptitle("Exp. 2: repulsive and damping forces, active state, tau2, tau3")
    save_and_close(plt, fig, out / "exp2_forces_torques.png")
    metrics = {"experiment": 2, "setup": {**{k: v for k, v in next(iter(runs.values()))[1]["setup"].items() if k != "xi"},
                                          "torque_profile": EXP2_PROFILE},
               "runs": {f"xi={xi:g}": m for xi, (_, m) in runs.items()}}
    (out / "exp2_metrics.json").write_text(json.dumps(metrics, indent=2))
    return metrics
