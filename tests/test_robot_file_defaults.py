"""The robot file is the one source of the defaults: ``Torso.justin()``'s torque limits, the simulator's
actuator saturation and the collision solids follow an edited shipped ``justin.toml`` (a second copy
of a number in the code would not)."""
from __future__ import annotations

import shutil
import tomllib

import numpy as np
import pytest

from torso_planner.control.experiments import _setup
from torso_planner.control.simulator import simulate
from torso_planner.errors import InvalidInputError
from torso_planner.model import shipped
from torso_planner.model import torso as torso_module
from torso_planner.model.collision_geometry import CollisionGeometry
from torso_planner.model.torso import Torso

from robot_fixtures import edit_file_copy, write_made_up


def _clear_caches():
    shipped.raw_shipped.cache_clear()
    torso_module._load_shipped_cached.cache_clear()


@pytest.fixture
def edited_shipped(tmp_path, monkeypatch):
    """The shipped robots folder replaced by a copy whose justin.toml has +-200 N m and other collision sizes."""
    src = shipped.shipped_dir()
    for p in src.glob("*.toml"):
        shutil.copy(p, tmp_path / p.name)
    text = (src / "justin.toml").read_text(encoding="utf-8")
    for key, value in (("tau2_limits_nm", "[-200.0, 200.0]"), ("tau3_limits_nm", "[-200.0, 200.0]"),
                       ("link2_radius_m", "0.07"), ("chest_half_width_m", "0.31"), ("payload_up_m", "-0.27")):
        text = edit_file_copy(text, key, value)
    (tmp_path / "justin.toml").write_text(text, encoding="utf-8")
    monkeypatch.setattr(shipped, "shipped_dir", lambda: tmp_path)
    _clear_caches()
    yield tmp_path
    monkeypatch.undo()
    _clear_caches()


def _saturated(torso, **kw):
    """(min, max) of the commanded tau2, tau3 [N m] under a huge extra torque of both signs."""
    _, _, dyn, ctl = _setup(0.1, 0.3, None, torso=torso)
    q0 = np.array([0.0, *np.radians([-10.0, 60.0])])
    lo, hi = [], []
    for sign in (1.0, -1.0):
        res = simulate(dyn, ctl, q0, 0.01, extra_torque=lambda t: np.array([0.0, sign * 1e4, sign * 1e4]), **kw)
        lo.append(res.tau_nm[:, 1:].min(axis=0))
        hi.append(res.tau_nm[:, 1:].max(axis=0))
    return np.min(lo, axis=0), np.max(hi, axis=0)


def test_justin_and_the_simulator_take_the_torque_limits_of_the_robot_file(edited_shipped):
    t = Torso.justin()
    assert t.tau_limits_nm == ((-200.0, 200.0), (-200.0, 200.0)) and t.name == "justin"
    assert Torso.justin(230.0).tau_limits_nm == ((-230.0, 230.0), (-230.0, 230.0))    # a given value overrides
    lo, hi = _saturated(t)
    assert lo.tolist() == [-200.0, -200.0] and hi.tolist() == [200.0, 200.0]
    lo, hi = _saturated(t, actuator_limit_nm=230.0)
    assert lo.tolist() == [-230.0, -230.0] and hi.tolist() == [230.0, 230.0]


def test_the_simulator_saturates_at_the_limits_of_the_torso_it_simulates(tmp_path):
    made_up = Torso.load(str(write_made_up(tmp_path)))               # tau2 [-215, 250], tau3 [-190, 240]
    lo, hi = _saturated(made_up)
    assert lo.tolist() == [-215.0, -190.0] and hi.tolist() == [250.0, 240.0]
    lo, hi = _saturated(made_up, actuator_limit_nm=((-100.0, 120.0), (-90.0, 80.0)))
    assert lo.tolist() == [-100.0, -90.0] and hi.tolist() == [120.0, 80.0]
    _, _, dyn, ctl = _setup(0.1, 0.3, None, torso=made_up)
    for bad in (-5.0, float("nan"), ((1.0, 0.0), (0.0, 1.0)), ((-1.0, 1.0),)):
        with pytest.raises(InvalidInputError, match="actuator_limit_nm"):
            simulate(dyn, ctl, np.radians([0.0, -10.0, 60.0]), 0.01, actuator_limit_nm=bad)


def test_the_collision_defaults_are_the_robot_files(edited_shipped):
    g = CollisionGeometry()
    assert (g.link2_radius_m, g.chest_half_width_m, g.payload_up_m) == (0.07, 0.31, -0.27)
    assert Torso.justin().collision == g
    assert CollisionGeometry(link3_radius_m=0.05).link2_radius_m == 0.07          # partial construction too


def test_the_collision_defaults_equal_the_shipped_collision_table():
    table = tomllib.loads(shipped.shipped_path("justin").read_text(encoding="utf-8"))["collision"]
    assert CollisionGeometry().as_dict() == {k: float(v) for k, v in table.items()}
    assert Torso.justin().collision == CollisionGeometry()
