"""Fuzzing the CLI's file inputs: task files, sidecars and CSV cells.

Whatever the bytes, `torso lift` and `torso check` answer with exit code 0, 1 or 2 and a message;
never a traceback and never an internal error.
"""
import contextlib
import io
import json
import shutil
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from torso_planner.cli.main import main
from torso_planner.tasks.lift import LiftTask

FIELDS = sorted(LiftTask.__dataclass_fields__)

scalars = st.one_of(
    st.none(), st.booleans(), st.integers(min_value=-10 ** 20, max_value=10 ** 20),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, 1e-9, 0.5, 10.0, 1e6, 1e308, -1.0]),
    st.text(max_size=12), st.sampled_from(["default", "none", "RRTConnect", "justin", "5", "no", ""]))
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=3),
                                                       st.dictionaries(st.text(max_size=8), inner, max_size=3)),
                      max_leaves=6)
nested_keys = st.sampled_from(["accel_margin_m_s2", "arm_reach_m", "hip_height_m", "foo", "tau_margin_nm"])
task_dicts = st.dictionaries(st.one_of(st.sampled_from(FIELDS), st.text(max_size=6)), st.one_of(
    values, st.dictionaries(nested_keys, scalars, max_size=3)), max_size=5)
SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)


def _run(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(argv)
    text = out.getvalue() + err.getvalue()
    assert rc in (0, 1, 2), (rc, text)
    assert "internal error" not in text and "Traceback" not in text, text
    if rc == 2:
        assert err.getvalue().strip(), "exit 2 without a message"
    return rc, text


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    d = tmp_path_factory.mktemp("good")
    rc, _ = _run(["lift", "--payload-kg", "10", "--rate-hz", "100", "--no-figures", "--out", str(d)])
    assert rc == 0
    return d


@SETTINGS
@given(task=task_dicts, as_toml=st.booleans(), junk=st.binary(max_size=40))
def test_task_files(task, as_toml, junk):
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        if as_toml:
            f = tmp / "t.toml"
            f.write_bytes(junk + b"\npayload_kg = 5\n")
        else:
            f = tmp / "t.json"
            f.write_text(json.dumps(task, default=str))
        # the overrides keep a valid random task fast; the file's own fields are validated first
        _run(["lift", "--task", str(f), "--time-limit-s", "0.2", "--gridpoints", "50", "--rate-hz", "100",
              "--no-figures", "--out", str(tmp / "o")])


def _paths(d, prefix=()):
    for k, v in d.items():
        yield prefix + (k,)
        if isinstance(v, dict) and len(prefix) < 2:
            yield from _paths(v, prefix + (k,))


@SETTINGS
@given(data=st.data(), value=values, delete=st.booleans())
def test_sidecars(good, data, value, delete):
    side = json.loads((good / "trajectory.json").read_text())
    path = data.draw(st.sampled_from(sorted(_paths(side))))
    node = side
    for k in path[:-1]:
        node = node[k]
    if delete:
        node.pop(path[-1])
    else:
        node[path[-1]] = value
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        shutil.copy(good / "trajectory.csv", tmp / "trajectory.csv")
        (tmp / "trajectory.json").write_text(json.dumps(side, default=str))
        _run(["check", str(tmp / "trajectory.csv")])


cells = st.one_of(st.text(max_size=30), st.sampled_from(['"', '"x', "1e308", "-1e308", "nan", "1_0", "0x10", "\x00",
                                                         "1e-400", "9" * 400, "\n", ",", "approach", "lift"]),
                  st.floats().map(repr))


@SETTINGS
@given(data=st.data(), n=st.integers(min_value=1, max_value=4))
def test_csv_cells(good, data, n):
    lines = (good / "trajectory.csv").read_text().splitlines()
    for _ in range(n):
        i = data.draw(st.integers(min_value=0, max_value=len(lines) - 1))
        cols = lines[i].split(",")
        j = data.draw(st.integers(min_value=0, max_value=len(cols) - 1))
        cols[j] = data.draw(cells)
        lines[i] = ",".join(cols)
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "trajectory.csv"
        f.write_text("\n".join(lines) + "\n")
        shutil.copy(good / "trajectory.json", Path(tmp) / "trajectory.json")
        rc, text = _run(["check", str(f)])
        assert rc != 0 or "VALID" in text
