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
