"""The capability map against the joint-space truth, the certified grasp test and the paper's claims."""
import json

import numpy as np
import pytest

from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso
from torso_planner.workspace.workspace import Workspace
from torso_planner.workspace.joint_truth import joint_space_valid
from torso_planner.tasks.capability import DEFAULT_SETTINGS, CapabilitySetting, capability_curve
from torso_planner.cli.main import main
from torso_planner.tasks.grasp import ReachModel

TORSO = Torso.justin()


def _truth_exists(d, payload, margins, step=0.0005):
    """A grasp pose valid for both load cases on a fine grid, by the joint-space truth."""
    lim = TORSO.tau_limits_nm
    c, r = ReachModel().disc(d)
    xs = np.arange(c[0] - r, c[0] + r, step)
    zs = np.arange(c[1] - r, c[1] + r, step)
    g = np.array(np.meshgrid(xs, zs)).reshape(2, -1).T
    g = g[(np.hypot(*(g - c).T) <= r) & (np.hypot(*g.T) <= 0.6)]
    ok = joint_space_valid(TORSO, Load.carried(TORSO), lim, margins, g)
    g = g[ok]
    return bool(joint_space_valid(TORSO, Load.carried(TORSO, payload), lim, margins, g).any())


@pytest.mark.parametrize("d", [0.3, 0.42, 0.6])
def test_largest_payload_brackets_the_joint_space_truth(d):
    s = CapabilitySetting("paper", "none", robust=False)
    c = capability_curve(s, [d])
    lo, hi = float(c.payload_kg[0]), float(c.upper_kg[0])
    assert 0 < lo <= hi <= lo + 0.06
    p = c.pose_m[0][None]                                      # the truth holds the payload at the reported pose
    lim, m0 = TORSO.tau_limits_nm, Margins.none()
    assert joint_space_valid(TORSO, Load.carried(TORSO), lim, m0, p)[0]
    assert joint_space_valid(TORSO, Load.carried(TORSO, lo - 1e-6), lim, m0, p)[0]
    assert not _truth_exists(d, hi + 0.3, m0)                  # and no pose of a fine grid holds more


def test_the_grasp_pose_holds_the_payload():
    for s in DEFAULT_SETTINGS[:2]:
        c = capability_curve(s, [0.35, 0.5])
        for i in range(2):
            top = float(c.payload_kg[i]) * (1.0 + s.payload_tolerance if s.robust else 1.0)
            ws = Workspace(TORSO, Load.carried(TORSO, top - 1e-3), TORSO.tau_limits_nm, s.margins_obj())
            wa = Workspace(TORSO, Load.carried(TORSO), TORSO.tau_limits_nm, s.margins_obj())
            p = c.pose_m[i]
            centre, radius = ReachModel().disc(c.distances_m[i])
            assert ws.valid(p) and wa.valid(p) and np.hypot(*(p - centre)) <= radius + 1e-12


def test_the_papers_claims():
    """Sec. II-C: 10 kg 'easily' and 20 kg 'still' from the floor at +-230 N m (the paper's region)."""
    d = np.round(np.arange(0.1, 1.0, 0.01), 6)
    paper = capability_curve(DEFAULT_SETTINGS[1], d, step_m=0.002, certify=False)
    r10, r20 = paper.range_for(10.0), paper.range_for(20.0)
    assert r10 and r10[1] - r10[0] > 0.4                         # 10 kg over a wide band of distances
    assert r20 and 0.3 < r20[0] < r20[1] < 0.6                   # 20 kg still, at about 0.35-0.5 m
    assert np.nanmax(paper.payload_kg) < 26.0                    # nothing above about 25 kg


def test_cli_writes_a_csv_and_figures_that_read_back(tmp_path, capsys):
    out = tmp_path / "cap"
    rc = main(["capability", "--out", str(out), "--d-min-m", "0.3", "--d-max-m", "0.5", "--step-mm", "10",
               "--confirm-step-mm", "100", "--settings", "default,none"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "10 kg between" in text and "lifts confirmed by planning" in text
    import csv
    rows = list(csv.DictReader(open(out / "capability.csv")))
    assert len(rows) == 21 and float(rows[10]["default_margins_payload_kg"]) > 10.0
    assert float(rows[10]["default_margins_upper_kg"]) >= float(rows[10]["default_margins_payload_kg"])
    summary = json.loads((out / "capability.json").read_text())
    assert summary["settings"][0]["confirmed"] >= 2
    assert (out / "capability.png").stat().st_size > 10_000 and (out / "capability_top.png").stat().st_size > 10_000


@pytest.mark.parametrize("argv,msg", [(["--step-mm", "0"], "--step-mm"), (["--settings", "fast"], "--settings"),
                                      (["--d-min-m", "2", "--d-max-m", "1"], "--d-min-m"), (["--jobs", "0"], "--jobs")])
def test_cli_bad_input(tmp_path, capsys, argv, msg):
    assert main(["capability", "--out", str(tmp_path / "x"), *argv]) == 2
    assert msg in capsys.readouterr().err
