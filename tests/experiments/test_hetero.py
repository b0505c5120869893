"""The different-DoF experiment (`lpa reproduce hetero`) at its tiny scale, and its pieces."""

import csv
import math

import numpy as np
import pytest

from local_procrustes.cli import main
from local_procrustes.experiments import hetero


def test_end_to_end_tiny(tmp_path, capsys):
    assert main(["reproduce", "hetero", "--scale", "tiny", "--out", str(tmp_path), "--quiet"]) == 0
    folder = tmp_path / "hetero"
    assert f"report: {folder / 'report.md'}" in capsys.readouterr().out
    with open(folder / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    config = hetero.SCALES["tiny"]
    methods = {r["method"] for r in rows}
    for pair in hetero.PAIRS:
        for method in config.methods:
            assert f"{pair}/{method}" in methods
        for mapping in hetero.MAPPINGS:
            assert f"{pair}/{mapping}/path" in methods
    # The narrower row width of each pair: toy 6 vs 4, UR10/UR5 9 vs 9, Panda/UR5 10 vs 9.
    widths = {r["pair"]: int(r["shared_dim"]) for r in rows}
    assert widths == {"toy": 4, "ur10_ur5": 9, "panda_ur5": 9}
    curve_rows = [r for r in rows if not r["method"].endswith("/path")]
    for r in curve_rows:
        assert int(r["n_candidates"]) == int(r["n_train"]) + int(r["n_unreachable"])
        assert math.isfinite(float(r["model_rmse"]))
    _check_mapping_accuracy(curve_rows, max(config.sizes))
    pngs = {p.stem for p in folder.glob("*.png")}
    assert {"hetero_mapping", "hetero_model", "hetero_trajectory"} <= pngs
    report = (folder / "report.md").read_text()
    assert "| paper claim | measured here | holds? |" in report
    assert "3-DoF -> 2-link" in report and "Panda -> UR5" in report


# PA's executed RMSE on UR10 -> UR5 (J = 9) with 1 600 pairs: 9.9 mm (BENCHMARKS.md, "Different
# numbers of joints", 1 000 held-out points), the error of the best affine map there.
_PA_UR10_UR5_FLOOR = 9.9e-3


def _check_mapping_accuracy(rows: list[dict], n: int) -> None:
    """What the maths fixes about the mappings of the tiny run, at N = `n`."""
    at = {(r["pair"], r["mapping"]): r for r in rows if int(r["n_train"]) == n}
    for pair, mappings in (
        ("ur10_ur5", hetero.MAPPINGS),
        ("panda_ur5", ("lpa_full",)),
    ):
        for mapping in mappings:
            # Position-matched pairs: both sides' x columns agree to workspace_pairs' IK
            # tolerance (1e-10 m), on the pairs and on the held-out points. A map over the
            # full widths (or J equal to both, a rotation) carries them onto themselves: a
            # few 1e-10 m of error, below 1e-9 m.
            assert float(at[(pair, mapping)]["mapping_rmse_x"]) < 1e-9, (pair, mapping)
    # J = both widths (UR10 -> UR5, 9 -> 9): the projections are rotations that PA's whitening
    # absorbs, so the global, per-cluster and full-width LPA are one map (BENCHMARKS.md).
    lpa = [float(at[("ur10_ur5", m)]["executed_rmse"]) for m in ("lpa", "lpa_local", "lpa_full")]
    assert max(lpa) - min(lpa) <= 1e-9 * max(lpa)
    # Least squares with p = 10 coefficients a column (9 source columns, an intercept) on N
    # pairs errs out of sample by E[MSE] = MSE_floor (1 + p / (N - p - 1)); the fitted map
    # varies with the draw of pairs, so the excess is allowed twice over. The held-out RMSE
    # over n_test points is itself an estimate: with max / RMSE <= 3 (1.8-2.3 on the paths
    # transferred in BENCHMARKS.md), its relative standard error is at most
    # 0.5 sqrt(3^2 - 1) / sqrt(n_test) (since E[e^4] <= max^2 E[e^2]); three are allowed.
    p, n_test = 10, hetero.SCALES["tiny"].n_test
    spread = 3 * 0.5 * math.sqrt(3**2 - 1) / math.sqrt(n_test)
    high = _PA_UR10_UR5_FLOOR * math.sqrt(1 + 2 * p / (n - p - 1)) * (1 + spread)
    assert float(at[("ur10_ur5", "pa")]["executed_rmse"]) <= high


def test_planar_2link_ik_inverts_fk_and_flags_unreachable():
    config = hetero.Config()
    _, target = hetero.arms("toy", config)
    q = target.sample(200, random_state=0)
    p = target.fk(q)
    q_back, ok = hetero.planar_2link_ik(target, *config.toy_target_links, p)
    assert ok.all()
    np.testing.assert_allclose(target.fk(q_back), p, atol=1e-12)
    far = np.array([[2.0, 0.0], [0.0, 0.0], [-0.5, -0.5]])  # too far, too close, behind
    q_far, ok_far = hetero.planar_2link_ik(target, *config.toy_target_links, far)
    assert not ok_far.any() and np.isnan(q_far).all()


def test_toy_pairs_drop_and_count_unreachable_points():
    config = hetero.Config()
    source, target = hetero.arms("toy", config)
    pairs = hetero.toy_pairs(config, 300, random_state=1)
    assert pairs.Z_source.shape == (300, 6) and pairs.Z_target.shape == (300, 4)
    # Some planar points of the 3-DoF arm are beyond the 2-link's elbow or shoulder range.
    assert pairs.n_unreachable > 0
    assert pairs.n_candidates == 300 + pairs.n_unreachable
    np.testing.assert_allclose(source.fk(pairs.Z_source[:, :3]), pairs.Z_source[:, 3:])
    np.testing.assert_allclose(target.fk(pairs.Z_target[:, :2]), pairs.Z_target[:, 2:], atol=1e-12)
    np.testing.assert_allclose(hetero.planar_view(pairs.Z_source[:, 3:]), pairs.Z_target[:, 2:])
    assert target.contains(pairs.Z_target[:, :2]).all()


def test_real_arm_pairs_share_positions():
    config = hetero.Config()
    for pair in ("ur10_ur5", "panda_ur5"):
        source, target = hetero.arms(pair, config)
        data = hetero.pairs_for(pair, config, 30, random_state=2)
        assert data.Z_source.shape == (30, source.n_joints + 3)
        assert data.Z_target.shape == (30, target.n_joints + 3)
        assert data.n_candidates == 30 + data.n_unreachable
        np.testing.assert_allclose(data.Z_source[:, -3:], data.Z_target[:, -3:], atol=1e-8)
        assert target.contains(data.Z_target[:, : target.n_joints]).all()


def test_unknown_pair_is_rejected():
    with pytest.raises(ValueError, match="unknown pair"):
        hetero.arms("puma_ur5", hetero.Config())
