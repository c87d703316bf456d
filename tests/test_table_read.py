"""Reading a trajectory CSV: the block-wise (numpy) reader reads every cell as ``float`` does, records
``cell_rounding`` of every rounded cell, and reports the first bad cell of the file exactly as a
row-by-row reader would, across blocks too."""
from __future__ import annotations

import numpy as np
import pytest

import torso_planner.verify.table as table
from torso_planner.errors import TrajectoryFileError
from torso_planner.verify.table import COLUMNS, NUMERIC_COLUMNS, TrajectoryTable, cell_rounding

ODD_CELLS = ("1_0", " 2.50 ", "+3", "-0", ".5", "5.", "1.5E-3", "2e+2", "7.125e1", "\u20031.25\u2003", "1e-400")


def _rows(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    rows = []
    for k in range(n):
        cells = {c: f"{rng.normal():.{rng.integers(0, 12)}f}" for c in NUMERIC_COLUMNS}
        cells["t_s"] = f"{0.001 * k:.9f}"
        cells["payload_kg"] = "1.5"
        if k % 3 == 1:                               # odd but valid spellings in the rounded columns
            for j, c in enumerate(NUMERIC_COLUMNS[4:16]):
                cells[c] = ODD_CELLS[(k + j) % len(ODD_CELLS)]
        rows.append([cells["t_s"], f"ph{k % 4}"] + [cells[c] for c in NUMERIC_COLUMNS[1:]])
    return rows


def _write(path, rows):
    path.write_text(",".join(COLUMNS) + "\n" + "".join(",".join(r) + "\n" for r in rows), encoding="utf-8")
    return path


@pytest.mark.parametrize("block", [7, 16384])
def test_values_and_rounding_are_those_of_each_cell(tmp_path, monkeypatch, block):
    monkeypatch.setattr(table, "_BLOCK_ROWS", block)
    rows = _rows(50)
    t = TrajectoryTable.read_csv(_write(tmp_path / "a.csv", rows))
    col = {c: i for i, c in enumerate(COLUMNS)}
    for k, r in enumerate(rows):
        assert t.q[k, 1] == float(r[col["q2_rad"]]) and t.ddq[k, 3] == float(r[col["ddq4_rad_s2"]])
        assert t.rounding.dq[k, 0] == np.float32(cell_rounding(r[col["dq1_rad_s"]].strip()))
        assert t.q[k, 2] == float(r[col["q3_rad"]]) and t.rounding.q[k, 2] == np.float32(
            cell_rounding(r[col["q3_rad"]].strip()))
    assert list(t.phase) == [r[1] for r in rows]


@pytest.mark.parametrize("bad, message", [("1.5\x00", "not a number"), ("nan", "NaN or inf"),
                                          ("1" + "0" * 70, "a 71-character cell"), ("2e13", "beyond the accepted magnitude")])
def test_a_bad_cell_is_named_with_its_line(tmp_path, bad, message):
    rows = _rows(30)
    rows[17][COLUMNS.index("dq2_rad_s")] = bad
    with pytest.raises(TrajectoryFileError, match=rf"line 19, column dq2_rad_s: .*{message}"):
        TrajectoryTable.read_csv(_write(tmp_path / "b.csv", rows))


def test_the_first_error_of_the_file_is_reported_across_blocks(tmp_path, monkeypatch):
    monkeypatch.setattr(table, "_BLOCK_ROWS", 8)
    rows = _rows(40)
    rows[5][COLUMNS.index("q1_rad")] = "abc"        # line 7, in the first block
    rows[3].append("1")                            # line 5: a field too many, before it
    with pytest.raises(TrajectoryFileError, match="line 5: 20 fields, header has 19"):
        TrajectoryTable.read_csv(_write(tmp_path / "c.csv", rows))
    rows[3].pop()
    rows[30].append("1")                           # line 32: a field too many, after the bad cell
    with pytest.raises(TrajectoryFileError, match="line 7, column q1_rad: not a number"):
        TrajectoryTable.read_csv(_write(tmp_path / "d.csv", rows))
