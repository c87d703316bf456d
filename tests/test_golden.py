"""Golden outputs: fixed-seed ``torso`` runs (tests/golden/record.py) must reproduce
tests/golden/expected/ byte for byte (timings, hosts and versions normalized away by record.py).

To re-record after an intended change of behaviour::

    .venv/bin/python tests/golden/record.py tests/golden/expected
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

GOLDEN = Path(__file__).resolve().parent / "golden"
RECORD = GOLDEN / "record.py"
EXPECTED = GOLDEN / "expected"


def _files(root: Path) -> set[str]:
    return {p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file()}


def _first_difference(expected: bytes, actual: bytes) -> str:
    """The first differing line of two files, as 'line N: expected ... / actual ...'."""
    exp_lines, act_lines = expected.split(b"\n"), actual.split(b"\n")
    for i, (e, a) in enumerate(zip(exp_lines, act_lines), start=1):
        if e != a:
            return (f"line {i}:\n      expected: {e.decode('utf-8', 'replace')[:300]!r}\n"
                    f"      actual:   {a.decode('utf-8', 'replace')[:300]!r}")
    n = min(len(exp_lines), len(act_lines)) + 1
    return (f"line {n}: expected has {len(exp_lines)} lines, actual has {len(act_lines)} "
            f"(one is a prefix of the other)")


@pytest.mark.slow
def test_golden_outputs_are_reproduced_byte_for_byte(tmp_path):
    assert EXPECTED.is_dir(), f"no golden outputs in {EXPECTED}"
    out = tmp_path / "golden"
    proc = subprocess.run([sys.executable, str(RECORD), str(out)], capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, f"record.py failed (exit {proc.returncode}):\n{proc.stderr[-4000:]}"

    expected, actual = _files(EXPECTED), _files(out)
    problems = []
    for rel in sorted(expected - actual):
        problems.append(f"{rel}: missing from the new recording")
    for rel in sorted(actual - expected):
        problems.append(f"{rel}: not in tests/golden/expected")
    for rel in sorted(expected & actual):
        e, a = (EXPECTED / rel).read_bytes(), (out / rel).read_bytes()
        if e != a:
            problems.append(f"{rel}: differs at {_first_difference(e, a)}")
    assert not problems, (f"{len(problems)} golden file(s) differ (new recording in {out}):\n  "
                          + "\n  ".join(problems))
