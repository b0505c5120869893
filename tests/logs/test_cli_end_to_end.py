"""The README's log path end to end: two bags -> pairs -> mapping -> a transferred bag."""

from __future__ import annotations

import numpy as np
import pytest

from local_procrustes.cli import main
from local_procrustes.logs import read_log
from local_procrustes.robots import load_description

JOINTS = [
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
]
J = ",".join(JOINTS)


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    d = tmp_path_factory.mktemp("e2e")
    assert main(["demo", "--bags", str(d / "bags")]) == 0
    return d


def test_bags_to_a_transferred_bag(bags):
    d = bags
    for arm in ("ur5", "ur10"):
        table = ["table", str(d / "bags" / arm), "--robot", arm, "-o", str(d / f"{arm}.csv")]
        assert main(table) == 0
    pair = ["pair", str(d / "ur5.csv"), str(d / "ur10.csv"), "--by", "time"]
    pair += ["--source-columns", J, "--target-columns", f"{J},x,y,z", "--match", f"{J}:{J}"]
    assert main([*pair, "-o", str(d / "pairs.csv")]) == 0
    # The bags themselves read with the log flags give the same pairs as their tables.
    direct = ["pair", str(d / "bags" / "ur5"), str(d / "bags" / "ur10"), "--by", "time"]
    direct += ["--source-columns", J, "--target-columns", J, "--match", f"{J}:{J}"]
    assert main([*direct, "-o", str(d / "pairs_direct.csv")]) == 0
    first = np.loadtxt(d / "pairs.csv", delimiter=",", skiprows=1)[:, :2]
    again = np.loadtxt(d / "pairs_direct.csv", delimiter=",", skiprows=1)[:, :2]
    np.testing.assert_array_equal(first, again)
    fit = ["fit", str(d / "ur5.csv"), str(d / "ur10.csv"), "--pairs", str(d / "pairs.csv")]
    fit += ["--source-columns", f"{J},x,y,z", "--target-columns", f"{J},x,y,z"]
    assert main([*fit, "-o", str(d / "m.npz")]) == 0
    out = d / "ur10_from_ur5"
    assert main(["transfer", str(d / "m.npz"), str(d / "ur5.csv"), "--format", "mcap", "-o",
                 str(out)]) == 0  # fmt: skip
    replay = read_log(out, robot="ur10")
    source = read_log(d / "bags" / "ur5")
    np.testing.assert_array_equal(replay.joint_names, JOINTS)
    # Both demo arms follow one joint path: the transferred joints are the source's, copied
    # exactly, at the source's stamps (float64 seconds since the epoch: 0.24 us resolution).
    np.testing.assert_allclose(replay.times, source.times, rtol=0, atol=1e-6)
    np.testing.assert_array_equal(replay.positions, source.positions)
    ur10 = load_description("ur10")
    np.testing.assert_allclose(replay.pose[:, :3], ur10.fk(replay.positions), atol=1e-12)


def test_a_gate_cannot_drop_rows_of_a_bag(bags, capsys):
    d = bags
    if not (d / "m.npz").exists():
        pytest.skip("needs the model of the first test")
    code = main(["transfer", str(d / "m.npz"), str(d / "ur5.csv"), "--format", "mcap",
                 "--support", "-o", str(d / "x")])  # fmt: skip
    assert code == 2 and not (d / "x").exists()
    assert "no gate" in capsys.readouterr().err
