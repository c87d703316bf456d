"""The grasp search is certified: it finds thin valid regions, and "no grasp pose" is never a sampling miss.

Oracle: the joint-space truth (IK + Table I + eq. 5) on a 0.5 mm grid over the reach disc.
"""
from dataclasses import replace

import numpy as np
import pytest

from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso
from torso_planner.workspace.workspace import Workspace
from torso_planner.workspace.joint_truth import joint_space_valid
from torso_planner.tasks.grasp import ReachModel, choose_grasp

TORSO = Torso.justin()


def _setup(payload, margins):
    la, ll = Load.carried(TORSO), Load.carried(TORSO, payload)
    lim = TORSO.tau_limits_nm
    return la, ll, Workspace(TORSO, la, lim, margins), Workspace(TORSO, ll, lim, margins)


def _truth_points(payload, d, margins, step=0.0005):
    la, ll, _, _ = _setup(payload, margins)
    c, r = ReachModel().disc(d)
    xs = np.arange(c[0] - r, c[0] + r, step)
    zs = np.arange(c[1] - r, c[1] + r, step)
    g = np.array(np.meshgrid(xs, zs)).reshape(2, -1).T
    g = g[(np.hypot(*(g - c).T) <= r) & (np.hypot(*g.T) <= TORSO.l2_m + TORSO.l3_m)]
    lim = TORSO.tau_limits_nm
    ok = joint_space_valid(TORSO, la, lim, margins, g) & joint_space_valid(TORSO, ll, lim, margins, g)
    return g[ok]


@pytest.mark.parametrize("payload,d", [(21.0, 0.40), (21.0, 0.45), (22.0, 0.41), (20.0, 0.52), (23.0, 0.42)])
def test_thin_valid_regions_are_found_and_the_pose_is_valid_by_the_truth(payload, d):
    """The regions of these cases are a few mm wide; a 5 mm grid search missed all of them."""
    m = Margins.none()
    assert len(_truth_points(payload, d, m)) > 0           # the oracle says a pose exists
    la, ll, wa, wl = _setup(payload, m)
    g = choose_grasp(ReachModel(), d, wa, wl)
    assert g.feasible, g.reason
    lim = TORSO.tau_limits_nm
    assert joint_space_valid(TORSO, la, lim, m, g.tcp[None]) & joint_space_valid(TORSO, ll, lim, m, g.tcp[None])


# The oracle (IK + Table I + eq. 5 with the torque margins) has no Cartesian clearance margin from the
# Table II arcs, so the cases with torque margins leave that one at 0 to keep the oracle exact.
_TORQUE_MARGINS = replace(Margins(), clearance_margin_m=0.0)


@pytest.mark.parametrize("payload,d,margins", [(24.0, 0.42, Margins.none()), (26.0, 0.40, Margins.none()),
                                               (19.0, 0.45, _TORQUE_MARGINS), (20.0, 0.45, _TORQUE_MARGINS),
                                               (19.5, 0.43, _TORQUE_MARGINS), (40.0, 0.5, Margins())])
def test_no_grasp_pose_means_none_exists(payload, d, margins):
    la, ll, wa, wl = _setup(payload, margins)
    g = choose_grasp(ReachModel(), d, wa, wl)
    if g.feasible:                                          # then the truth must agree
        assert len(_truth_points(payload, d, margins)) > 0
    else:
        assert len(_truth_points(payload, d, margins)) == 0
        assert "no grasp pose" in g.reason


def test_the_chosen_pose_is_near_the_best_on_a_fine_grid():
    """The score it maximises (min of both clearances and the reach slack) is not beaten on a 1 mm grid."""
    from torso_planner.tasks.grasp import _score
    _, _, wa, wl = _setup(10.0, Margins())
    c, r = ReachModel().disc(0.5)
    g = choose_grasp(ReachModel(), 0.5, wa, wl)
    xs = np.arange(c[0] - r, c[0] + r, 0.001)
    zs = np.arange(c[1] - r, c[1] + r, 0.001)
    pts = np.array(np.meshgrid(xs, zs)).reshape(2, -1).T
    assert g.feasible and _score(wa, wl, c, r, pts).max() <= g.clearance_m + 1e-4
