"""URDF loading (optional extra ``urdf``): the arm_3dof URDF equals the DH model."""

from pathlib import Path

import numpy as np
import pytest

from local_procrustes.robots import arm_3dof, from_urdf, solve_ik

pytest.importorskip("yourdfpy", reason="yourdfpy is not installed (pip install '.[urdf]')")

URDF = Path(__file__).resolve().parents[1] / "data" / "arm_3dof.urdf"


def test_urdf_arm_3dof_matches_dh_model():
    urdf_arm = from_urdf(URDF, "base_link", "tool0")
    dh_arm = arm_3dof(0.3, 0.25)
    assert urdf_arm.n_joints == 3 and urdf_arm.dh is None
    np.testing.assert_allclose(urdf_arm.limits, dh_arm.limits, atol=1e-15)
    q = dh_arm.sample(2000, random_state=0)
    np.testing.assert_allclose(urdf_arm.fk(q), dh_arm.fk(q), rtol=0, atol=1e-12)
    np.testing.assert_allclose(urdf_arm.jacobian(q), dh_arm.jacobian(q), rtol=0, atol=1e-12)


def test_urdf_from_string_and_sub_chain():
    text = URDF.read_text()
    full = from_urdf(text, "base_link", "tool0")
    # The chain up to the forearm link ends at the elbow: the tip is l1 along the upper arm.
    elbow = from_urdf(text, "base_link", "forearm")
    q = full.sample(100, random_state=1)
    r = 0.3 * np.cos(q[:, 1])
    expected = np.column_stack([np.cos(q[:, 0]) * r, np.sin(q[:, 0]) * r, 0.3 * np.sin(q[:, 1])])
    np.testing.assert_allclose(elbow.fk(q), expected, atol=1e-12)
    ok = solve_ik(full, full.fk(q), np.clip(q + 0.1, *full.limits.T)).success
    assert ok.all()


def test_urdf_bad_links_and_paths():
    with pytest.raises(ValueError, match="not a link"):
        from_urdf(URDF, "base_link", "hand")
    with pytest.raises(ValueError, match="not below"):
        from_urdf(URDF, "tool0", "base_link")
    with pytest.raises(ValueError, match="not found"):
        from_urdf("/nonexistent/robot.urdf", "a", "b")
    with pytest.raises(TypeError):
        from_urdf(42, "a", "b")
