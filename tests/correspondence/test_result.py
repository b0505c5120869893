"""Correspondences: positions kept and checked, rows taken, the table layout."""

import numpy as np
import pytest

from local_procrustes.correspondence import Correspondences


def _pairs(**positions):
    return Correspondences([0, 1, 2], [1, 2, 4], [1.0, 0.5, 0.2], 3, 6, "time", {}, **positions)


def test_positions_are_checked_kept_and_written():
    found = _pairs(source_position=[0.0, 1.0, 2.0], target_position=[1.2, 2.0, 3.7])
    assert found.interpolated
    assert found.table_columns[-2:] == ["source_position", "target_position"]
    np.testing.assert_allclose(found.as_table()[:, 4], [1.2, 2.0, 3.7])
    kept = found.select(0.4)
    np.testing.assert_allclose(kept.target_position, [1.2, 2.0])
    Xs, Xt = np.arange(3.0)[:, None], (np.arange(6.0) ** 2)[:, None]
    _, b = found.take(Xs, Xt)
    np.testing.assert_allclose(b[:, 0], [1.44, 4.0, 13.69], atol=1e-12)  # a quadratic: exact
    _, whole = found.take(Xs, Xt, interpolate=False)
    np.testing.assert_array_equal(whole[:, 0], [1.0, 4.0, 16.0])
    with pytest.raises(TypeError, match="interpolate"):
        found.take(Xs, Xt, interpolate="yes")
    plain = _pairs()
    assert not plain.interpolated and plain.as_table().shape == (3, 3)
    with pytest.raises(ValueError, match="target_position must lie within the 6 rows"):
        _pairs(target_position=[0.0, 1.0, 5.5])
    with pytest.raises(ValueError, match="one entry a pair"):
        _pairs(source_position=[0.0, 1.0])


@pytest.mark.parametrize(
    "positions",
    [{}, {"source_position": [0.0, 1.0, 2.0], "target_position": [1.2, 2.0, 3.7]}],
    ids=["rows", "positions"],
)
def test_from_table_reverses_as_table(positions):
    found = _pairs(**positions)
    back = Correspondences.from_table(found.as_table(), found.table_columns, n_source=3, n_target=6)
    for name in ("source_index", "target_index", "confidence"):
        np.testing.assert_array_equal(getattr(back, name), getattr(found, name))
    assert (back.n_source, back.n_target, back.method) == (3, 6, "table")
    assert back.table_columns == found.table_columns
    np.testing.assert_array_equal(back.as_table(), found.as_table())
    Xs, Xt = np.arange(3.0)[:, None], (np.arange(6.0) ** 2)[:, None]
    for a, b in zip(back.take(Xs, Xt), found.take(Xs, Xt), strict=True):
        np.testing.assert_array_equal(a, b)


def test_from_table_by_name_or_position_and_without_confidence():
    # Columns found by name in any order; without names the first two are the rows.
    table = np.array([[9.0, 4.0, 2.0], [9.0, 1.0, 0.0]])
    named = Correspondences.from_table(
        table, ["extra", "target_row", "source_row"], n_source=3, n_target=6
    )
    np.testing.assert_array_equal(named.source_index, [2, 0])
    np.testing.assert_array_equal(named.target_index, [4, 1])
    np.testing.assert_array_equal(named.confidence, [1.0, 1.0])
    bare = Correspondences.from_table([[0, 5], [2, 3]], n_source=3, n_target=6)
    np.testing.assert_array_equal(bare.target_index, [5, 3])
    assert not bare.interpolated


@pytest.mark.parametrize(
    ("table", "columns", "message"),
    [
        ([[0, 6, 1.0]], None, "p.csv, pair 1: target row 6 is outside the 6 data rows"),
        ([[0, 1], [-1, 0]], None, "p.csv, pair 2: source row -1 is outside the 3 data rows"),
        ([[0.5, 1]], None, "p.csv: row indices must be whole numbers"),
        ([[np.nan, 1]], None, "p.csv: row indices must be whole numbers"),
        ([[0], [1]], None, "p.csv must have columns source_row,target_row"),
        ([[0, 1, 2.5]], ["source_row", "target_row", "source_position"], "source_position 2.5"),
        ([[0, 1]], ["source_row"], "p.csv has 2 columns but 1 names"),
        ([0, 1], None, "p.csv must be a 2-D table"),
    ],
)
def test_from_table_names_the_bad_pair(table, columns, message):
    with pytest.raises(ValueError, match=message.replace(".", r"\.")):
        Correspondences.from_table(table, columns, n_source=3, n_target=6, label="p.csv")
