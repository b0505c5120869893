import numpy as np
import pytest

from local_procrustes.io import read_table, write_table


@pytest.fixture
def table():
    rng = np.random.default_rng(0)
    data = rng.normal(size=(7, 4)) * 10.0 ** rng.integers(-8, 8, size=(7, 4))
    data[0, 0] = 3.0  # an integral value, written without a decimal point
    return data, ["q1", "q2", "x", "y"]


@pytest.mark.parametrize("suffix", [".csv", ".npy"])
def test_round_trip_is_exact(tmp_path, table, suffix):
    data, names = table
    path = tmp_path / f"t{suffix}"
    write_table(path, data, names)
    back, back_names = read_table(path)
    np.testing.assert_array_equal(back, data)
    assert back_names == (names if suffix == ".csv" else ["c0", "c1", "c2", "c3"])


def test_columns_by_name_index_and_negative_index(tmp_path, table):
    data, names = table
    path = tmp_path / "t.csv"
    write_table(path, data, names)
    sub, sub_names = read_table(path, ["y", 0, "-2"])
    np.testing.assert_array_equal(sub, data[:, [3, 0, 2]])
    assert sub_names == ["y", "q1", "x"]


def test_headerless_csv_gets_generated_names(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text("1,2\n3,4.5\n")
    data, names = read_table(path)
    np.testing.assert_array_equal(data, [[1, 2], [3, 4.5]])
    assert names == ["c0", "c1"]


@pytest.mark.parametrize(
    ("text", "columns", "message"),
    [
        ("a,b\n1,2\n3\n", None, "line 3: 1 fields, but the table has 2 columns"),
        ("a,b\n1,oops\n", None, "line 2, column 'b': 'oops' is not a number"),
        ("a,b\n1,2\n", ["c"], "has no column 'c'; its columns are: a, b"),
        ("a,b\n1,2\n", [5], "column index 5 is out of range"),
        ("a,b\n1,2\n", ["a", 0], "name the same column twice"),
        ("a,a\n1,2\n", None, "repeats column names"),
        ("", None, "is empty"),
        ("a,b\n", None, "no data rows"),
        ("a,b\n1,nan\n", None, "column 'b' is nan"),
    ],
)
def test_clear_errors(tmp_path, text, columns, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        read_table(path, columns)


def test_missing_file_and_binary_junk(tmp_path):
    with pytest.raises(FileNotFoundError, match="no data file"):
        read_table(tmp_path / "nope.csv")
    junk = tmp_path / "junk.csv"
    junk.write_bytes(b"\xff\xfe\x00\x81")
    with pytest.raises(ValueError, match="not a UTF-8 text CSV"):
        read_table(junk)


def test_npy_with_objects_or_wrong_shape_is_refused(tmp_path):
    path = tmp_path / "obj.npy"
    np.save(path, np.array([{"a": 1}], dtype=object), allow_pickle=True)
    with pytest.raises(ValueError, match="pickled objects are refused"):
        read_table(path)
    path3 = tmp_path / "cube.npy"
    np.save(path3, np.zeros((2, 2, 2)))
    with pytest.raises(ValueError, match=r"shape \(2, 2, 2\)"):
        read_table(path3)


def test_write_checks_names_and_leaves_nothing_half_written(tmp_path, table, monkeypatch):
    data, names = table
    path = tmp_path / "out.npy"
    with pytest.raises(ValueError, match="3 column names for a table of 4 columns"):
        write_table(path, data, names[:3])
    write_table(path, data, names)
    before = path.read_bytes()

    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(np, "save", broken)
    with pytest.raises(OSError, match="disk full"):
        write_table(path, data[:2], names)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.npy"]


# -- issue 16: headers, delimiters, one numbering, streaming ---------------------------
@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("q1,q2,,q4\n1,2,3,4\n", r"line 1: the header has an empty column name \(column 3 of 4"),
        (" ,b\n1,2\n", r"empty column name \(column 1 of 2"),
        (
            "q1;q2;x;y\n1;2;3;4\n",
            r"line 1: the header 'q1;q2;x;y' is one column \(the file seems to be semicolon-sep",
        ),
        ("q1\tq2\n1\t2\n", r"tab-separated"),
        ("1;2\n3;4\n", r"semicolon-separated"),
        (
            "a,b\n1,2\n3,4;5\n",
            r"line 3, column 'b': '4;5' is not a number \(the file seems to be semicolon",
        ),
    ],
)
def test_header_and_delimiter_errors(tmp_path, text, message):
    path = tmp_path / "t.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=message):
        read_table(path)


@pytest.mark.parametrize(
    ("bad", "what"), [("nan", "is nan"), ("inf", "is inf"), ("x", "'x' is not")]
)
def test_one_numbering_for_every_value_error(tmp_path, bad, what):
    # line 1 is the header, two blank lines: the bad value is on line 6 of the file
    path = tmp_path / "t.csv"
    path.write_text(f"a,b\n1,2\n\n\n3,4\n5,{bad}\n")
    with pytest.raises(ValueError, match=rf"t\.csv, line 6, column 'b'.*{what}"):
        read_table(path)


def test_npy_non_finite_values_name_the_row(tmp_path):
    path = tmp_path / "t.npy"
    arr = np.zeros((5, 2))
    arr[3, 1] = np.nan
    np.save(path, arr)
    with pytest.raises(ValueError, match=r"row 4 \(0-based index 3\), column 'c1' is nan"):
        read_table(path)


def test_streaming_in_chunks_equals_reading_at_once(tmp_path, monkeypatch):
    from local_procrustes import io

    rng = np.random.default_rng(1)
    data = rng.normal(size=(5000, 3))
    path = tmp_path / "t.csv"
    write_table(path, data, ["a", "b", "c"])
    monkeypatch.setattr(io, "BLOCK_BYTES", 4096)  # ~60 rows a chunk
    table = io.open_table(path, ["c", "a"])
    chunks = list(table)
    assert len(chunks) > 50 and table.names == ["c", "a"]
    np.testing.assert_array_equal(np.concatenate(chunks), data[:, [2, 0]])
    assert table.position() == path.stat().st_size


def test_defect_in_a_late_chunk_has_its_exact_line(tmp_path, monkeypatch):
    from local_procrustes import io

    lines = ["a,b"] + [f"{i},{i}.5" for i in range(3000)]
    lines.insert(2001, "")  # a blank line before the defect shifts it by one
    lines[2500] = '7,"seven"'
    path = tmp_path / "t.csv"
    path.write_text("\n".join(lines) + "\n")
    monkeypatch.setattr(io, "BLOCK_BYTES", 2048)
    with pytest.raises(ValueError, match=r"line 2501, column 'b': 'seven' is not a number"):
        read_table(path)


def test_numbers_only_python_reads_and_text_in_other_columns(tmp_path, monkeypatch):
    from local_procrustes import io

    monkeypatch.setattr(io, "BLOCK_BYTES", 1024)
    rows = [f"2026-01-01T00:00:{i:02d},{i},{i * 2}" for i in range(60)] * 10
    rows[400] = "stamp,1_000, 2"  # underscores: Python's float reads them, pyarrow's not
    path = tmp_path / "t.csv"
    path.write_text("time,x,y\n" + "\n".join(rows) + "\n")
    data, names = read_table(path, ["x", "y"])
    assert names == ["x", "y"] and data.shape == (600, 2)
    np.testing.assert_array_equal(data[400], [1000.0, 2.0])
    np.testing.assert_array_equal(data[401], [41.0, 82.0])
    with pytest.raises(ValueError, match="line 2, column 'time'"):
        read_table(path)  # every column, time stamps included


def test_table_writer_streams_and_is_atomic(tmp_path):
    from local_procrustes.io import TableWriter

    rng = np.random.default_rng(2)
    data = rng.normal(size=(300, 2)) * 10.0 ** rng.integers(-300, 300, size=(300, 2))
    for suffix in (".csv", ".npy"):
        path = tmp_path / f"o{suffix}"
        with TableWriter(path, ["u", "v"]) as out:
            for start in range(0, 300, 70):
                out.write(data[start : start + 70])
                assert not path.exists()
        back, _ = read_table(path)
        np.testing.assert_array_equal(back, data)
        with pytest.raises(RuntimeError), TableWriter(path, ["u", "v"]) as out:
            out.write(data[:5])
            raise RuntimeError("interrupted")
        np.testing.assert_array_equal(read_table(path)[0], data)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o.csv", "o.npy"]


# -- property-based: random tables are read exactly or refused clearly -----------------
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_cells = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False).map(repr),
    st.integers(-(10**20), 10**20).map(str),
    st.sampled_from(["", " ", "nan", "inf", "-inf", "x", "1;2", "1e999", '"3"', "1_0", "\t4"]),
    st.text(alphabet=st.characters(codec="utf-8", exclude_characters="\r\n\x00"), max_size=4),
)


@settings(
    max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    header=st.one_of(
        st.none(),
        st.lists(st.sampled_from(["a", "b", "c", "", " d", "a;b"]), min_size=1, max_size=4),
    ),
    rows=st.lists(st.lists(_cells, min_size=1, max_size=4), max_size=12),
    columns=st.one_of(st.none(), st.lists(st.sampled_from(["a", "b", 0, -1, 3, "9"]), max_size=2)),
    block=st.sampled_from([64, 1 << 22]),
)
def test_random_tables_read_exactly_or_fail_clearly(tmp_path_factory, header, rows, columns, block):
    import csv
    import io as stdio
    import math

    from local_procrustes import io

    io.BLOCK_BYTES, saved_block = block, io.BLOCK_BYTES
    buffer = stdio.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    for row in ([header] if header is not None else []) + rows:
        writer.writerow(row)
    path = tmp_path_factory.mktemp("t") / "t.csv"
    path.write_text(buffer.getvalue(), encoding="utf-8")
    try:
        data, names = read_table(path, columns)
    except (ValueError, TypeError) as err:
        assert str(path) in str(err) or "columns" in str(err)
        return
    finally:
        io.BLOCK_BYTES = saved_block
    # read: the first non-blank line is the header unless it is all numbers; every value
    # is the Python float of its cell, in the selected columns
    kept = [r for r in ([header] if header is not None else []) + rows if any(c.strip() for c in r)]
    if all(_is_float(c) for c in kept[0]):
        width, all_names = len(kept[0]), [f"c{j}" for j in range(len(kept[0]))]
    else:
        all_names, kept = [h.strip() for h in kept[0]], kept[1:]
        width = len(all_names)
    assert data.shape == (len(kept), len(names)) and np.isfinite(data).all()
    idx = [all_names.index(n) for n in names]
    for row, got in zip(kept, data, strict=True):
        assert len(row) == width
        assert [float(row[j]) for j in idx] == list(got)
        assert all(math.isfinite(v) for v in got)


def _is_float(text):
    try:
        float(text)
    except ValueError:
        return False
    return True


def test_column_indices_is_the_one_column_selection():
    from local_procrustes.io import column_indices

    names = ["x", "y", "3", "z"]
    assert column_indices(["z", "0", 1], names) == [3, 0, 1]
    assert column_indices(["-1", "3"], names) == [3, 2]  # "3" is a column's name
    with pytest.raises(ValueError, match=r"log\.csv has no column 'w'; its columns are: x, y"):
        column_indices(["w"], names, "log.csv")
    with pytest.raises(ValueError, match="column index 4 is out of range for the table"):
        column_indices([4], names)
    with pytest.raises(ValueError, match="name the same column twice"):
        column_indices(["x", "0"], names)
