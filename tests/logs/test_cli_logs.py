"""``lpa table`` and the log branch of ``lpa inspect``, on real bags."""

from __future__ import annotations

import argparse
import csv

import numpy as np
import pytest

from local_procrustes.cli import inspect as inspect_cmd
from local_procrustes.cli import table as table_cmd
from local_procrustes.logs import read_log
from local_procrustes.logs._demo import DEMO_JOINTS


def lpa(argv):
    """Run a command module of this file's two (``table`` may not be registered yet)."""
    parser = argparse.ArgumentParser(prog="lpa")
    sub = parser.add_subparsers(dest="command", required=True)
    for command in (table_cmd, inspect_cmd):
        command.add_parser(sub).set_defaults(run=command.run)
    args = parser.parse_args(argv)
    return args.run(args)


@pytest.fixture
def demo(demo_bags):
    return demo_bags


def test_table_csv_and_parquet(demo, tmp_path, capsys):
    out = tmp_path / "ur5.csv"
    joints = "elbow_joint,shoulder_pan_joint"
    assert (
        lpa(["table", str(demo["ur5"]), "--joints", joints, "--robot", "ur5", "-o", str(out)]) == 0
    )
    with open(out) as handle:
        rows = list(csv.reader(handle))
    assert rows[0] == ["time", "elbow_joint", "shoulder_pan_joint", "x", "y", "z"]
    values = np.array(rows[1:], dtype=float)
    log = read_log(demo["ur5"], robot="ur5").select(["elbow_joint", "shoulder_pan_joint"])
    np.testing.assert_array_equal(values, log.table()[1])  # CSV values read back exactly
    assert "1001 rows x 6 columns" in capsys.readouterr().out
    pq_out = tmp_path / "ur10.parquet"
    assert lpa(["table", str(demo["ur10"]), "--rate", "50", "-o", str(pq_out)]) == 0
    import pyarrow.parquet as pq

    table = pq.read_table(pq_out)
    assert table.column_names == ["time", *DEMO_JOINTS]
    assert np.allclose(np.diff(table.column("time").to_numpy()), 0.02, atol=1e-6)


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--topic", "/nope"], "topic '/nope' is not in"),
        (["--joints", "knee"], "unknown joint name(s) knee"),
        (["--urdf", "x.urdf"], "--urdf needs --tip"),
    ],
)
def test_bad_input_one_line_exit_2_nothing_written(demo, tmp_path, capsys, extra, message):
    out = tmp_path / "t.csv"
    assert lpa(["table", str(demo["ur5"]), *extra, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_corrupt_bag_exit_2(demo, tmp_path, capsys):
    (mcap,) = demo["ur5"].glob("*.mcap")
    broken = tmp_path / "broken.mcap"
    broken.write_bytes(mcap.read_bytes()[:5000])
    assert lpa(["table", str(broken), "-o", str(tmp_path / "t.csv")]) == 2
    err = capsys.readouterr().err
    assert "cannot read the recording" in err and err.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["broken.mcap"]


def test_inspect_a_bag(demo, capsys):
    assert lpa(["inspect", str(demo["ur10"])]) == 0
    out = capsys.readouterr().out
    assert "/joint_states  sensor_msgs/msg/JointState  1626 messages, 125 Hz" in out
    assert "joints: " + ", ".join(DEMO_JOINTS) in out
    assert "time span:" in out
