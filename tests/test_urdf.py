"""URDF import/export via Pinocchio's URDF parser, and the MJCF export (one model, three formats)."""
import math
import tomllib

import numpy as np
import pinocchio as pin
import pytest

from torso_planner.model.torso import Torso
from torso_planner.model.dynamics import S_MATRIX, TorsoDynamics
from torso_planner.model.robot_file import RobotFileError, load_robot
from torso_planner.model.torso import GRAVITY_M_S2
from torso_planner.model.urdf import coupling_dict, dumps_coupling, load_urdf, pinocchio_model, to_urdf, torso_from_urdf

from robot_fixtures import write_made_up


@pytest.fixture
def made_up(tmp_path):
    return load_robot(write_made_up(tmp_path))


@pytest.mark.parametrize("which", ["justin", "made-up"])
def test_export_then_import_gives_the_same_torso(which, made_up):
    t = Torso.preset("justin") if which == "justin" else made_up
    back = torso_from_urdf(to_urdf(t), tomllib.loads(dumps_coupling(t)))
    assert back == t


def test_the_urdf_alone_carries_symmetric_limits_and_the_coupled_bounds(made_up):
    c = coupling_dict(made_up)
    del c["actuators"]                      # without the coupling file's limits: the URDF's symmetric effort
    t = torso_from_urdf(to_urdf(made_up), c)
    assert t.tau_limits_nm == ((-250.0, 250.0), (-240.0, 240.0))
    assert t.q23_range_rad == made_up.q23_range_rad        # from q4's limits: q4 = -(q2 + q3)
    assert t.speed_limits_rad_s == made_up.speed_limits_rad_s and t.l2_m == 0.34 and t.l3_m == 0.26


def test_pinocchio_gravity_of_the_exported_urdf_equals_the_closed_form(made_up):
    model = pinocchio_model(made_up)
    data = model.createData()
    rng = np.random.default_rng(0)
    for payload in (0.0,):
        for _ in range(20):
            q1 = rng.uniform(-1.0, 1.0)
            q23 = np.array([rng.uniform(-1.0, 1.5), rng.uniform(0.1, 2.3)])
            qf = S_MATRIX @ np.array([q1, *q23])
            tau = S_MATRIX.T @ pin.rnea(model, data, qf, np.zeros(4), np.zeros(4))
            f = np.array([0.0, -made_up.upper_body_mass_kg * GRAVITY_M_S2])
            closed = -made_up.jacobian(q23).T @ f
            assert np.allclose(tau[1:], closed, atol=1e-9) and abs(tau[0]) < 1e-9
    # and the full dynamics (velocities, accelerations, q1 turning) equal the model built in code
    dyn = TorsoDynamics(made_up)
    q, qd, qdd = (rng.uniform(-1, 1, (10, 3)) for _ in range(3))
    q[:, 2] = np.abs(q[:, 2]) + 0.2
    ours = dyn.inverse_dynamics(q, qd, qdd)
    for i in range(10):
        tf = pin.rnea(model, data, S_MATRIX @ q[i], S_MATRIX @ qd[i], S_MATRIX @ qdd[i])
        assert np.allclose(S_MATRIX.T @ tf, ours[i], atol=1e-9)


def test_the_urdf_files_round_trip_through_the_cli(tmp_path, capsys, made_up):
    from torso_planner.cli.main import main
    src = tmp_path / "made_up.toml"
    assert main(["robot", "export", str(src), "--urdf", str(tmp_path / "m.urdf"), "--mjcf", str(tmp_path / "m.xml"),
                 "--toml", str(tmp_path / "full.toml")]) == 0
    assert (tmp_path / "m.coupling.toml").is_file()
    assert main(["robot", "import", str(tmp_path / "m.urdf"), "--coupling", str(tmp_path / "m.coupling.toml"),
                 "-o", str(tmp_path / "back.toml")]) == 0
    assert load_robot(tmp_path / "back.toml") == made_up == load_robot(tmp_path / "full.toml")
    assert load_urdf(tmp_path / "m.urdf", tmp_path / "m.coupling.toml") == made_up
    capsys.readouterr()


def test_the_mjcf_export_is_the_same_model(tmp_path, made_up):
    import mujoco
    from torso_planner.cli.main import main
    assert main(["robot", "export", str(tmp_path / "made_up.toml"), "--mjcf", str(tmp_path / "m.xml")]) == 0
    m = mujoco.MjModel.from_xml_path(str(tmp_path / "m.xml"))
    chest = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "chest")
    assert math.isclose(m.body_mass[chest], made_up.upper_body_mass_kg)
    assert np.allclose(m.body_inertia[chest], made_up.upper_body_izz_kgm2)
    rng = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i): tuple(m.actuator_ctrlrange[i]) for i in range(m.nu)}
    assert rng["tau2"] == (-215.0, 250.0) and rng["tau3"] == (-190.0, 240.0)


def _urdf(made_up, old, new, count=1):
    x = to_urdf(made_up)
    assert x.count(old) >= count, old
    return x.replace(old, new, count)


def _cpl(made_up):
    return tomllib.loads(dumps_coupling(made_up))


@pytest.mark.parametrize("edit,match", [
    (('<link name="tcp"/>', '<link name="tcp"/>\n  <joint name="wrist" type="revolute"><parent link="chest"/>'
      '<child link="hand"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
      '<link name="hand"/>'), r"not a serial torso chain: 5 moving joints \(q1, q2, q3, q4, wrist\)"),
    (('<parent link="link3"/>', '<parent link="link2"/>'), r"not a serial torso chain"),
    (('<joint name="q3" type="revolute">', '<joint name="q3" type="prismatic">'), r"joint 'q3'.*JointModelP"),
    (('<joint name="q3" type="revolute">\n    <parent link="link2"/>\n    <child link="link3"/>\n'
      '    <origin xyz="0 0 0.34" rpy="0 0 0"/>\n    <axis xyz="0 1 0"/>',
      '<joint name="q3" type="revolute">\n    <parent link="link2"/>\n    <child link="link3"/>\n'
      '    <origin xyz="0 0 0.34" rpy="0 0 0"/>\n    <axis xyz="1 0 0"/>'), r"joint 'q3'.*about \+y"),
    (('<origin xyz="0 0 0.34" rpy="0 0 0"/>', '<origin xyz="0.05 0 0.34" rpy="0 0 0"/>'),
     r"joint 'q3'.*origin is \[0.05, 0.0, 0.34\]"),
    (('<origin xyz="0 0 0.26" rpy="0 0 0"/>', '<origin xyz="0 0 0.26" rpy="0 0.1 0"/>'), r"joint 'q4'.*rotated"),
    (('<link name="link2">', '<link name="link2">\n    <inertial><mass value="5"/><inertia ixx="0.1" ixy="0" '
      'ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>'), r"joint 'q2'.*5 kg.*massless"),
    (('<inertial><origin xyz="0 0 0"', '<inertial><origin xyz="0.1 0 0"'), r"joint 'q4'.*centre of mass"),
    (('ixx="1.2"', 'ixx="2.0"'), r"joint 'q4'.*not isotropic"),
    (('<robot name=', '<robo name='), r"Pinocchio cannot parse the URDF"),
])
def test_a_urdf_that_is_not_the_torso_chain_is_refused_naming_the_joint(made_up, edit, match):
    with pytest.raises(RobotFileError, match=match):
        torso_from_urdf(_urdf(made_up, *edit), _cpl(made_up))


def test_a_mimic_joint_cannot_stand_in_for_the_coupling(made_up):
    x = _urdf(made_up, '<joint name="q4" type="revolute">', '<joint name="q4" type="revolute">\n'
              '    <mimic joint="q3" multiplier="-1" offset="0"/>')
    with pytest.raises(RobotFileError, match=r"joint 'q4'.*<mimic joint='q3'>.*cannot express q4 = -\(q2 \+ q3\)"):
        torso_from_urdf(x, _cpl(made_up))


@pytest.mark.parametrize("edit,match", [
    (lambda c: c.pop("coupling"), r"coupling: missing"),
    (lambda c: c.__setitem__("colour", 1), r"colour: unknown key or table of a coupling file"),
    (lambda c: c["urdf"].__setitem__("joints", ["a", "b", "c", "d"]), r"joint 'a'.*the URDF's chain is"),
    (lambda c: c["coupling"].__setitem__("q4_coefficients", [-1.0, 1.0]), r"q4 = -\(q2 \+ q3\)"),
    (lambda c: c["actuators"].__setitem__("tau9", [1, 2]), r"actuators.tau9: unknown key"),
])
def test_a_bad_coupling_file_is_refused_by_name(made_up, edit, match):
    c = _cpl(made_up)
    edit(c)
    with pytest.raises(RobotFileError, match=match):
        torso_from_urdf(to_urdf(made_up), c)


def test_bad_urdf_import_exits_2_with_the_joint(tmp_path, capsys, made_up):
    from torso_planner.cli.main import main
    (tmp_path / "bad.urdf").write_text(_urdf(made_up, '<origin xyz="0 0 0.26" rpy="0 0 0"/>',
                                             '<origin xyz="0 0.2 0.26" rpy="0 0 0"/>'))
    (tmp_path / "c.toml").write_text(dumps_coupling(made_up))
    rc = main(["robot", "import", str(tmp_path / "bad.urdf"), "--coupling", str(tmp_path / "c.toml"),
               "-o", str(tmp_path / "r.toml")])
    err = capsys.readouterr().err
    assert rc == 2 and "joint 'q4'" in err and "Traceback" not in err and not (tmp_path / "r.toml").exists()
    rc = main(["robot", "import", str(tmp_path / "missing.urdf"), "--coupling", str(tmp_path / "c.toml"),
               "-o", str(tmp_path / "r.toml")])
    assert rc == 2 and "cannot read the URDF" in capsys.readouterr().err
