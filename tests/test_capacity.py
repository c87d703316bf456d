"""The closed-form payload capacity of a point agrees with Workspace.valid just below and above it."""
import numpy as np
import pytest

from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso
from torso_planner.workspace.workspace import Workspace
from torso_planner.workspace.capacity import payload_capacity_kg


@pytest.mark.parametrize("margins", [Margins.none(), Margins(), Margins(0.5, 20.0, 5.0, 0.0, 0.0)])
@pytest.mark.parametrize("limit", [230.0, 140.0])
def test_capacity_is_the_edge_of_validity(margins, limit):
    torso = Torso.justin()
    lim = ((-limit, limit), (-limit, limit))
    rng = np.random.default_rng(3)
    pts = rng.uniform([-0.6, -0.6], [0.6, 0.6], size=(4000, 2))
    kin = Workspace(torso, Load(0.0), ((-1e9, 1e9), (-1e9, 1e9)), margins).valid(pts)
    cap = payload_capacity_kg(torso, margins, lim, pts)
    finite = kin & np.isfinite(cap) & (cap > 0.02) & (cap < 900)
    assert finite.sum() > 300
    for k in np.flatnonzero(finite)[:300]:
        p = pts[k]
        assert Workspace(torso, Load.carried(torso, cap[k] - 0.01), lim, margins).valid(p), (p, cap[k])
        assert not Workspace(torso, Load.carried(torso, cap[k] + 0.01), lim, margins).valid(p), (p, cap[k])
    # where the capacity is -inf, even the bare upper body is invalid (among kinematically valid points)
    neg = kin & (cap == -np.inf)
    for k in np.flatnonzero(neg)[:50]:
        assert not Workspace(torso, Load.carried(torso, 0.0), lim, margins).valid(pts[k])
