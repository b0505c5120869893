"""The real-arms experiment end to end at its tiny scale (example-robot-data arms)."""

import csv

import pytest

from local_procrustes.cli import main
from local_procrustes.experiments import realarms
from local_procrustes.mappings import mapping_names

pytest.importorskip("yourdfpy", reason="yourdfpy is not installed (extra 'urdf')")
try:
    realarms.load_description("ur5")
except ImportError:  # pragma: no cover - depends on the environment
    pytest.skip(
        "example-robot-data is not installed (extra 'descriptions')", allow_module_level=True
    )


def test_realarms_tiny_end_to_end(tmp_path, capsys):
    assert (
        main(["reproduce", "realarms", "--scale", "tiny", "--out", str(tmp_path), "--quiet"]) == 0
    )
    folder = tmp_path / "realarms"
    assert f"report: {folder / 'report.md'}" in capsys.readouterr().out
    with open(folder / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    config = realarms.SCALES["tiny"]
    pairs = {realarms.pair_name(s, t) for s, t, _ in config.pairs}
    assert {r["pair"] for r in rows} == pairs
    for r in rows:
        assert float(r["rmse"]) <= float(r["max_error"])
    # gp_identity needs rows of one width: absent on the Panda -> UR5 (10 -> 9 columns) pair.
    assert not [r for r in rows if r["pair"] == "panda_ur5" and r["method"] == "gp_identity"]
    picked = {r["picked"] for r in rows if r["method"] == "auto"}
    assert picked and picked <= set(mapping_names())
    png = folder / "realarms_data_efficiency.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    report = (folder / "report.md").read_text()
    assert "| paper claim | measured here | holds? |" in report
    assert "(realarms_data_efficiency.png)" in report
    assert "where LPA stands" in report


def test_same_command_pairs_share_joints_and_workspace_pairs_share_positions():
    Zs, Zt, target = realarms.make_pairs("ur5", "ur10", "joints", 50, seed=0)
    assert target.n_joints == 6
    assert Zs.shape == Zt.shape == (50, 9)
    assert (Zs[:, :6] == Zt[:, :6]).all()
    Ws, Wt, _ = realarms.make_pairs("panda", "ur5", "workspace", 20, seed=0)
    assert Ws.shape == (20, 10) and Wt.shape == (20, 9)
    # workspace_pairs solves IK to 1e-10 m.
    assert abs(Ws[:, 7:] - Wt[:, 6:]).max() < 1e-9
    with pytest.raises(ValueError, match="different numbers of joints"):
        realarms.make_pairs("panda", "ur5", "joints", 5, seed=0)
