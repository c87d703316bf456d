"""``torso capability``: where on the floor can the robot lift how much? (largest payload vs distance)."""
from __future__ import annotations

import json
import math
import os
import time
from dataclasses import replace

import numpy as np

from torso_planner.cli.robot_arg import add_torso_argument, resolve
from torso_planner.errors import InvalidInputError
from torso_planner.tasks.capability import DEFAULT_SETTINGS, CapabilitySetting
from torso_planner.files import locked_directory, output_directory, write_text_atomic
from torso_planner.tasks import capability as cap
from torso_planner.tasks.capability_plots import plot_curves, plot_top_view
from torso_planner.cli.commands import COMMANDS


def register(sub) -> None:
    p = sub.add_parser("capability", help=COMMANDS["capability"][1],
                       description=__doc__)
    p.add_argument("--out", default="out/capability", help="output directory")
    add_torso_argument(p)
    p.add_argument("--settings", default="default,none,140",
                   help="comma-separated curves: default (default margins, robust), none (the paper's exact region, "
                        "nominal), 140 (+-140 N m, default margins), or LIMIT:MARGINS:ROBUST e.g. 200:none:nominal")
    p.add_argument("--d-min-m", type=float, default=0.0, help="smallest object distance [m] (0)")
    p.add_argument("--d-max-m", type=float, default=1.1, help="largest object distance [m] (1.1)")
    p.add_argument("--step-mm", type=float, default=1.0, help="distance step and grasp-grid spacing [mm] (1)")
    p.add_argument("--confirm-step-mm", type=float, default=50.0,
                   help="plan, retime and verify the lift at the found payload every this many mm (0: never; 50)")
    p.add_argument("--no-certify", action="store_true", help="skip the certified upper bound (faster, lower bound only)")
    p.add_argument("--jobs", type=int, default=None,
                   help=f"worker processes for the map and the confirmations (default: the usable CPUs, {usable_cpus()} "
                        "here); the outputs are the same for any number")
    p.add_argument("--no-figures", action="store_true", help="write only the CSV and JSON")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(func=run)


def usable_cpus() -> int:
    """The CPUs this process may run on (``os.sched_getaffinity`` where available, else ``os.cpu_count``)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _settings(text: str):
    named = {"default": DEFAULT_SETTINGS[0], "none": DEFAULT_SETTINGS[1], "140": DEFAULT_SETTINGS[2]}
    out = []
    for item in (t.strip() for t in text.split(",") if t.strip()):
        if item in named:
            out.append(named[item])
            continue
        parts = item.split(":")
        if len(parts) > 3:
            raise InvalidInputError("--settings", f"{item!r} has {len(parts)} fields; expected LIMIT[:MARGINS[:ROBUST]] "
                                                  "(at most 3, e.g. 200:none:nominal) or default, none, 140")
        try:
            lim = float(parts[0])
            margins = parts[1] if len(parts) > 1 else "default"
            robust = (parts[2] if len(parts) > 2 else "robust") == "robust"
        except (ValueError, IndexError):
            raise InvalidInputError("--settings", f"expected default, none, 140 or LIMIT:MARGINS:ROBUST, got {item!r}") from None
        if not (0.0 < lim <= 1e6) or margins not in ("default", "none") or parts[2:3] not in ([], ["robust"], ["nominal"]):
            raise InvalidInputError("--settings", f"{item!r}: LIMIT in (0, 1e6] N m, MARGINS default|none, "
                                                  f"ROBUST robust|nominal")
        out.append(CapabilitySetting(f"+-{lim:g} N m, {margins} margins, {'robust' if robust else 'nominal'}",
                                     margins, lim, robust))
    if not out:
        raise InvalidInputError("--settings", "names no curve")
    return out


def run(args) -> int:
    if not (0.0 <= args.d_min_m < args.d_max_m <= 5.0):
        raise InvalidInputError("--d-min-m/--d-max-m", f"need 0 <= d-min < d-max <= 5 m, got {args.d_min_m:g}, "
                                                       f"{args.d_max_m:g}")
    if not (0.1 <= args.step_mm <= 100.0):
        raise InvalidInputError("--step-mm", f"must be in [0.1, 100] mm, got {args.step_mm:g}")
    if not (args.confirm_step_mm == 0.0 or args.step_mm <= args.confirm_step_mm <= 5000.0):
        raise InvalidInputError("--confirm-step-mm", f"must be 0 or in [--step-mm, 5000] mm, got {args.confirm_step_mm:g}")
    jobs = min(usable_cpus(), 64) if args.jobs is None else args.jobs
    if not (1 <= jobs <= 64):
        raise InvalidInputError("--jobs", f"must be in [1, 64], got {jobs}")
    settings = _settings(args.settings)
    torso = resolve(args.torso)
    step = args.step_mm / 1000.0
    n = int(math.floor((args.d_max_m - args.d_min_m) / step + 1e-9)) + 1
    d = np.round(args.d_min_m + step * np.arange(n), 9)
    out = output_directory(args.out)
    t0 = time.perf_counter()
    curves = cap.capability_map(settings, d, step_m=step, certify=not args.no_certify, jobs=jobs, torso=torso)
    t_map = time.perf_counter() - t0
    if args.confirm_step_mm:
        every = max(1, int(round(args.confirm_step_mm / args.step_mm)))
        confirms = cap.confirm_curves(curves, [c.distances_m[::every] for c in curves], torso=torso, jobs=jobs)
        curves = [replace(c, confirm=done) for c, done in zip(curves, confirms)]
    t_all = time.perf_counter() - t0
    summary = {"robot": torso.name, "settings": [], "map_s": round(t_map, 3), "total_s": round(t_all, 3), "distances": int(d.size)}
    for c in curves:
        ok = np.isfinite(c.payload_kg)
        k = int(np.nanargmax(np.where(ok, c.payload_kg, -1.0))) if ok.any() else None
        entry = {"name": c.setting.name, "max_payload_kg": None if k is None else round(float(c.payload_kg[k]), 2),
                 "at_distance_m": None if k is None else round(float(c.distances_m[k]), 4),
                 "binding_at_max": None if k is None else c.binding[k]}
        for m in (5.0, 10.0, 15.0, 20.0):
            rng = c.range_for(m)
            entry[f"range_{m:g}kg_m"] = None if rng is None else [round(v, 3) for v in rng]
        fails = [(dd, st, mo) for dd, (st, mo) in sorted(c.confirm.items()) if st != "ok"]
        entry["confirmed"] = len(c.confirm) - len(fails)
        entry["motion_failed"] = [{"distance_m": dd, "status": st, "motion_payload_kg": mo} for dd, st, mo in fails]
        summary["settings"].append(entry)
    with locked_directory(out, "torso capability"):
        files = {"csv": str(cap.write_csv(curves, out / "capability.csv"))}
        if not args.no_figures:
            files["curves_png"] = str(plot_curves(curves, out / "capability.png"))
            files["top_view_png"] = str(plot_top_view(curves[0], torso.q1_range_rad, out / "capability_top.png"))
        files["json"] = str(write_text_atomic(out / "capability.json", json.dumps(dict(summary, files=files), indent=1)))
    if args.json:
        print(json.dumps(dict(summary, files=files)))
        return 0
    print(f"{d.size} distances {d[0]:g}-{d[-1]:g} m, {len(curves)} settings: map in {t_map:.1f} s, "
          f"{t_all:.1f} s with the planned confirmations")
    for e in summary["settings"]:
        if e["max_payload_kg"] is None:
            print(f"  {e['name']}: nothing liftable from the floor at any distance")
            continue
        r10, r20 = e["range_10kg_m"], e["range_20kg_m"]
        print(f"  {e['name']}: at most {e['max_payload_kg']:g} kg (at {e['at_distance_m']:g} m, limited by "
              f"{e['binding_at_max']}); 10 kg " + (f"between {r10[0]:g} and {r10[1]:g} m" if r10 else "nowhere")
              + "; 20 kg " + (f"between {r20[0]:g} and {r20[1]:g} m" if r20 else "nowhere")
              + f"; {e['confirmed']} lifts confirmed by planning"
              + (f", {len(e['motion_failed'])} failed in motion" if e["motion_failed"] else ""))
    for k, v in files.items():
        print(f"wrote {v}")
    return 0
