"""The scene lifts' clearances that docs/scenes.md quotes, measured from the code as it is.

    python -m benchmarks.scene_numbers        # prints a markdown table (about a minute)

For every shipped scene task (10 kg, RRTConnect, seed 0): the certified and the smallest evaluated
clearance of the dense re-check with the binding pair, and the smallest distance of the held payload
(the scene's object) to each of the robot's own solids over the held phases (the exact numpy
``self_table``).
"""
from __future__ import annotations

import numpy as np

from torso_planner.tasks.lift import LiftTask, solve_lift
from torso_planner.tasks.scene_lift import collision_model
from torso_planner.world.distance import self_table

TASKS = (("open-floor", None), ("mobile-base", None), ("in-bin", None), ("under-table", None),
         ("place-table", "on-table"), ("place-shelf", "on-shelf"))


def measure(scene: str, place: str | None) -> dict:
    """One task's numbers [m] (see the module docstring)."""
    r = solve_lift(LiftTask(scene=scene, place=place, payload_kg=10.0))
    if not r.ok:
        return {"task": scene, "status": f"{r.status}: {r.reason}"}
    model = collision_model(r.task)
    worst = {}
    for phase, hold in r.holds.items():
        q = r.table.q[r.table.phase == phase, :3]
        d = self_table(model.parts(q, held=True, payload_offset_m=hold))
        for j, name in enumerate(("l2", "l3", "chest")):
            k = int(np.argmin(d[:, j]))
            if d[k, j] < worst.get(name, (np.inf, ""))[0]:
                worst[name] = (float(d[k, j]), phase)
    c = r.collision
    return {"task": scene + (f" -> {place}" if place else ""), "status": "ok", "certified": c.min_clearance_m,
            "evaluated": c.min_evaluated_m, "binding": f"{c.part} to {c.obstacle!r} in the {c.phase}", **worst}


def main(argv=None) -> int:
    print("| task | certified | evaluated (binding) | payload to l2 | to l3 | to chest |")
    print("| --- | ---: | --- | ---: | ---: | ---: |")
    for scene, place in TASKS:
        m = measure(scene, place)
        if m["status"] != "ok":
            print(f"| {m['task']} | {m['status']} | | | | |")
            continue
        mm = lambda v: f"{v[0] * 1e3:.1f} mm ({v[1]})"  # noqa: E731
        print(f"| {m['task']} | {m['certified'] * 1e3:.1f} mm | {m['evaluated'] * 1e3:.1f} mm ({m['binding']}) | "
              f"{mm(m['l2'])} | {mm(m['l3'])} | {mm(m['chest'])} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
