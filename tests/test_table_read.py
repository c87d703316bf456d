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


def _rows(n: int, seed: int = 0, cell=lambda rng: f"{rng.normal():.{rng.integers(0, 12)}f}", odd=ODD_CELLS,
          phase=lambda k: f"ph{k % 4}"):
    """``n`` rows of random ``cell(rng)`` numbers, every third one with the spellings ``odd`` in its
    rounded columns (odd but valid), the phase names ``phase(k)``."""
    rng = np.random.default_rng(seed)
    rows = []
    for k in range(n):
        cells = {c: cell(rng) for c in NUMERIC_COLUMNS}
        cells["t_s"] = f"{0.001 * k:.9f}"
        cells["payload_kg"] = "1.5"
        if k % 3 == 1:
            for j, c in enumerate(NUMERIC_COLUMNS[4:16]):
                cells[c] = odd[(k + j) % len(odd)]
        rows.append([cells["t_s"], phase(k)] + [cells[c] for c in NUMERIC_COLUMNS[1:]])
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


PLAIN_CELLS = ("+3", "-0", ".5", "5.", "1.5E-3", "2e+2", "7.125e1", "1e-400", "-4.0e-05", "9.99999999999e+11")
"""Valid spellings the plain-file reader takes (every character one of a decimal number's)."""


def _csv_reader_table(path):
    """The table as the ``csv``-module reader reads it (the reference of the plain-file reader)."""
    import csv
    from pathlib import Path
    with open(path, newline="", encoding="utf-8-sig") as fh:
        return table._read(Path(path), csv.reader(fh, strict=True))


def _assert_same(a, b):
    for name in ("t_s", "payload_kg", "tcp", "q", "dq", "ddq", "tau"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape
        assert np.array_equal(np.ascontiguousarray(x).view(np.int64), np.ascontiguousarray(y).view(np.int64)), name
    for name in ("t_s", "q", "dq", "ddq"):
        x, y = getattr(a.rounding, name), getattr(b.rounding, name)
        assert x.dtype == y.dtype == np.float32 and np.array_equal(x, y), name
    assert a.phase.tolist() == b.phase.tolist()


def _plain_rows(n: int, seed: int = 1):
    """Rows as a plain file has them: %g numbers of every magnitude, ``PLAIN_CELLS``, non-ASCII phases."""
    return _rows(n, seed, cell=lambda rng: f"{rng.normal() * 10.0 ** rng.integers(-9, 4):.{rng.integers(1, 13)}g}",
                 odd=PLAIN_CELLS, phase=lambda k: ("approach", "grasp", "lift-off", "Übergabe")[(k // 7) % 4])


@pytest.mark.parametrize("variant", ["lf", "crlf", "bom", "no-final-newline", "reordered", "extra-column",
                                     "small-blocks"])
def test_plain_files_are_read_fast_and_equal_the_csv_reader(tmp_path, monkeypatch, variant):
    """Every plain variant is taken by the fast reader (``_read_plain`` not None) and gives the csv
    module's table bit for bit: values, rounding of every rounded cell, phase names."""
    import torso_planner.verify.table_plain as plain
    rows, header = _plain_rows(300), list(COLUMNS)
    if variant == "small-blocks":
        monkeypatch.setattr(plain, "BLOCK_BYTES", 97)     # block bounds inside rows, many blocks
    if variant == "reordered":
        order = [5, 0, 18, 1] + [j for j in range(19) if j not in (5, 0, 18, 1)]
        header, rows = [header[j] for j in order], [[r[j] for j in order] for r in rows]
    if variant == "extra-column":
        header, rows = header + ["note"], [r + [f"{k}"] for k, r in enumerate(rows)]
    end = "\r\n" if variant == "crlf" else "\n"
    text = end.join(",".join(r) for r in [header] + rows) + ("" if variant == "no-final-newline" else end)
    path = tmp_path / "p.csv"
    path.write_bytes((b"\xef\xbb\xbf" if variant == "bom" else b"") + text.encode("utf-8"))
    fast = table._read_plain(path)
    assert fast is not None and len(fast) == 300
    _assert_same(fast, _csv_reader_table(path))
    _assert_same(TrajectoryTable.read_csv(path), fast)


@pytest.mark.parametrize("edit", ["underscore", "blank", "quoted", "blank-line", "lone-cr", "few-cells"])
def test_files_that_are_not_plain_are_read_by_the_csv_reader(tmp_path, edit):
    """A valid file the plain reader does not take (``_read_plain`` is None) is still read, as before."""
    rows = _plain_rows(40)
    j = COLUMNS.index("dq2_rad_s")
    lines = [",".join(COLUMNS)] + [",".join(r) for r in rows]
    if edit == "underscore":
        lines[9] = ",".join(rows[8][:j] + ["1_0"] + rows[8][j + 1:])
    elif edit == "blank":
        lines[9] = ",".join(rows[8][:j] + [" 2.5 "] + rows[8][j + 1:])
    elif edit == "quoted":
        lines[9] = ",".join(rows[8][:j] + ['"2.5"'] + rows[8][j + 1:])
    elif edit == "blank-line":
        lines.insert(9, "")
    elif edit == "lone-cr":
        lines[9] = lines[9] + "\r"
    path = tmp_path / "n.csv"
    text = "\n".join(lines) + "\n"
    if edit == "few-cells":
        text = text.replace("\n", "\n1,2\n", 1)            # a short row: the csv reader names its line
        path.write_text(text, encoding="utf-8")
        assert table._read_plain(path) is None
        with pytest.raises(TrajectoryFileError, match="line 2: 2 fields, header has 19"):
            TrajectoryTable.read_csv(path)
        return
    path.write_text(text, encoding="utf-8", newline="")
    assert table._read_plain(path) is None
    t = TrajectoryTable.read_csv(path)
    _assert_same(t, _csv_reader_table(path))
    if edit in ("underscore", "blank", "quoted"):
        assert t.dq[8, 1] == {"underscore": 10.0, "blank": 2.5, "quoted": 2.5}[edit]


_H = ",".join(COLUMNS).encode()
_Z = b",0" * 17


@pytest.mark.parametrize("name", [b"lift\x0c", b"\xc2\xa0", b"lift\xe2\x80\x83"])
def test_phase_names_with_whitespace_at_their_ends_are_stripped_as_before(tmp_path, name):
    """Whitespace the plain reader would keep (form feed, no-break and em spaces) sends the file to the csv
    reader, which strips it (a fuzzing review found the plain reader kept it)."""
    path = tmp_path / "w.csv"
    path.write_bytes(_H + b"\n0," + name + _Z + b"\n1,lift" + _Z + b"\n")
    assert table._read_plain(path) is None
    assert TrajectoryTable.read_csv(path).phase.tolist() == [name.decode().strip(), "lift"]


def test_invalid_utf8_anywhere_is_unreadable_as_before(tmp_path):
    path = tmp_path / "u.csv"
    path.write_bytes(_H + b",note\n0," + _Z + b",\xff\n1," + _Z + b",\n")   # in a column nobody reads
    assert table._read_plain(path) is None
    with pytest.raises(TrajectoryFileError, match="cannot read: 'utf-8' codec"):
        TrajectoryTable.read_csv(path)


@pytest.mark.parametrize("cell, message", [("0e99999999999999999999", "exponent beyond"),
                                           ("1.5e-401", "exponent beyond")])
def test_a_rounded_cell_whose_precision_is_no_number_is_named(tmp_path, monkeypatch, cell, message):
    """Its value is finite (0), but its rounding is not: both readers name it (before, an OverflowError
    escaped from the exponent, found by fuzzing), also when a later block of the file has a bad cell."""
    import torso_planner.verify.table_plain as plain
    monkeypatch.setattr(plain, "BLOCK_BYTES", 64)
    j = COLUMNS.index("q2_rad")
    row = ["0"] * len(COLUMNS)
    row[1] = ""
    rows = [list(row), list(row), list(row)]
    rows[0][j], rows[1][0], rows[2][0], rows[2][-1] = cell, "1", "2", "x"
    path = tmp_path / "e.csv"
    path.write_text(",".join(COLUMNS) + "\n" + "".join(",".join(r) + "\n" for r in rows))
    with pytest.raises(TrajectoryFileError, match=rf"line 2, column q2_rad: {cell}: .*{message}"):
        TrajectoryTable.read_csv(path)
    with pytest.raises(TrajectoryFileError, match=rf"line 2, column q2_rad: {cell}: .*{message}"):
        _csv_reader_table(path)


def test_a_subnormal_value_as_our_writer_may_write_it_is_read(tmp_path):
    path = tmp_path / "s.csv"
    path.write_bytes(_H + b"\n0,,0,0,0,0,4.94065645841e-324" + b",0" * 12 + b"\n1," + _Z + b"\n")
    t = TrajectoryTable.read_csv(path)
    assert table._read_plain(path) is not None and t.q[0, 1] == 5e-324 and t.rounding.q[0, 1] == 0.0
    _assert_same(t, _csv_reader_table(path))


@pytest.mark.parametrize("cell, rounding", [("0", 0.0), ("-0", 0.0), ("0e3", 0.0), ("0e350", 0.0), ("0.", 0.0),
                                            ("0.0", 0.05), ("0.000", 5e-4), ("3", 0.5), ("3e2", 50.0)])
def test_a_zero_without_fraction_digits_is_exact(tmp_path, cell, rounding):
    """"0e3" must not claim +-500 (a review found a file whose ddq cells, all "0e3", hid the inertial
    torque from torso check); both readers and ``cell_rounding`` agree."""
    assert cell_rounding(cell) == rounding
    path = tmp_path / "z.csv"
    path.write_bytes(_H + b"\n0,,0,0,0,0,0,0,0,0,0,0,0,0," + cell.encode() + b",0,0,0,0\n1," + _Z + b"\n")
    t = TrajectoryTable.read_csv(path)
    assert t.rounding.ddq[0, 1] == np.float32(rounding)                  # the cell is ddq2
    _assert_same(t, _csv_reader_table(path))
