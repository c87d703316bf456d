"""The capability map and its confirmations on worker processes give the serial results exactly.

``capability_map`` with ``jobs`` > 1 computes each setting's grid lower bound over all distances in
one task and certifies chunks of distances in others; ``confirm_curves`` makes every confirmation
a task. Both must equal ``jobs=1`` (the golden ``torso capability --jobs 1`` run) value for value,
and ``torso capability`` must default to every usable CPU.
"""
from __future__ import annotations

import os

import numpy as np
import pytest

from torso_planner.cli import capability as cli_capability
from torso_planner.cli.main import main
from torso_planner.tasks import capability as cap
from torso_planner.tasks.capability import DEFAULT_SETTINGS, CapabilitySetting, capability_map, confirm_curves

SETTINGS = (*DEFAULT_SETTINGS, CapabilitySetting("+-200 N m, no margins, nominal", "none", 200.0, robust=False))


def _same_curves(a, b) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert x.setting == y.setting
        for field in ("distances_m", "payload_kg", "upper_kg", "pose_m"):
            u, v = getattr(x, field), getattr(y, field)
            assert u.shape == v.shape and np.array_equal(u.view(np.int64), v.view(np.int64)), field
        assert x.binding == y.binding
        assert x.timings["n_raised"] == y.timings["n_raised"]


def test_the_map_on_worker_processes_is_the_serial_map():
    d = np.round(np.arange(0.0, 1.1 + 1e-9, 0.02), 6)
    serial = capability_map(SETTINGS, d, step_m=0.01, jobs=1)
    assert sum(int(np.isfinite(c.payload_kg).sum()) for c in serial) > 40       # liftable and unliftable distances
    assert any(c.timings["n_raised"] for c in serial) and any(not np.isfinite(c.payload_kg).all() for c in serial)
    for jobs in (2, 3):
        _same_curves(capability_map(SETTINGS, d, step_m=0.01, jobs=jobs), serial)
    uncertified = capability_map(SETTINGS[:2], d, step_m=0.01, certify=False, jobs=1)
    _same_curves(capability_map(SETTINGS[:2], d, step_m=0.01, certify=False, jobs=2), uncertified)


def test_confirmations_on_worker_processes_are_the_serial_ones():
    d = np.array([0.3, 0.45, 0.46])
    curves = capability_map(DEFAULT_SETTINGS[:2], d, step_m=0.005, jobs=1)
    asked = [[0.3, 0.45, 0.45], [0.46, 0.3]]                 # a repeated distance is confirmed once
    serial = confirm_curves(curves, asked, jobs=1)
    assert [list(s) for s in serial] == [[0.3, 0.45], [0.46, 0.3]]
    assert any(st == "ok" for s in serial for st, _ in s.values())
    assert any(st != "ok" and mo is not None for s in serial for st, mo in s.values())   # a bisected motion payload
    assert confirm_curves(curves, asked, jobs=2) == serial
    assert cap.confirm_by_planning(curves[1], [0.46, 0.3], jobs=2) == serial[1]


def test_usable_cpus_is_the_affinity_set():
    expected = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    assert cli_capability.usable_cpus() == expected >= 1


@pytest.mark.parametrize("argv, jobs", [([], 3), (["--jobs", "1"], 1), (["--jobs", "2"], 2)])
def test_the_command_uses_every_usable_cpu_by_default(tmp_path, monkeypatch, argv, jobs):
    seen = []
    real_map, real_confirm = cap.capability_map, cap.confirm_curves

    def fake_map(*a, **k):
        seen.append(("map", k["jobs"]))
        return real_map(*a, **dict(k, jobs=1))

    def fake_confirm(*a, **k):
        seen.append(("confirm", k["jobs"]))
        return real_confirm(*a, **dict(k, jobs=1))
    monkeypatch.setattr(cli_capability, "usable_cpus", lambda: 3)
    monkeypatch.setattr(cap, "capability_map", fake_map)
    monkeypatch.setattr(cap, "confirm_curves", fake_confirm)
    rc = main(["capability", "--out", str(tmp_path / "c"), "--d-min-m", "0.4", "--d-max-m", "0.45", "--step-mm", "50",
               "--confirm-step-mm", "50", "--settings", "none", "--no-figures", *argv])
    assert rc == 0 and seen == [("map", jobs), ("confirm", jobs)]
