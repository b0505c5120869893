"""LeRobot datasets in both layouts (v2.1, v3.0), written with pyarrow, against the truth."""

from __future__ import annotations

import json

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from local_procrustes.logs import lerobot_summary, parse_episodes, read_lerobot, read_log, summary

MOTORS = ["shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll", "gripper"]


def _frames(rng, n_episodes=4, length=30, scale=1.0):
    eps = []
    for e in range(n_episodes):
        eps.append(
            {
                "episode_index": np.full(length, e, np.int64),
                "frame_index": np.arange(length, dtype=np.int64),
                "timestamp": (np.arange(length) / 30.0).astype(np.float32),
                "observation.state": (rng.uniform(-1, 1, (length, 6)) * scale).astype(np.float32),
                "action": (rng.uniform(-1, 1, (length, 6)) * scale).astype(np.float32),
            }
        )
    return eps


def _table(ep):
    cols = {}
    for k, v in ep.items():
        if v.ndim == 2:
            cols[k] = pa.array(list(v), type=pa.list_(pa.float32()))
        else:
            cols[k] = pa.array(v)
    return pa.table(cols)


def _info(version, names, fps=30, robot="so100"):
    feat = {"dtype": "float32", "shape": [6]}
    if names is not None:
        feat["names"] = names
    return {
        "codebase_version": version,
        "robot_type": robot,
        "fps": fps,
        "total_frames": 120,
        "features": {
            "observation.state": dict(feat),
            "action": dict(feat),
            "observation.images.top": {"dtype": "video", "shape": [480, 640, 3]},
            "timestamp": {"dtype": "float32", "shape": [1], "names": None},
        },
    }


def write_v21(root, eps, names=MOTORS):
    (root / "meta").mkdir(parents=True)
    (root / "meta" / "info.json").write_text(json.dumps(_info("v2.1", names)))
    for ep in eps:
        e = int(ep["episode_index"][0])
        path = root / "data" / "chunk-000" / f"episode_{e:06d}.parquet"
        path.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(_table(ep), path)
    return root


def write_v30(root, eps, names=MOTORS, per_file=3):
    (root / "meta").mkdir(parents=True)
    (root / "meta" / "info.json").write_text(json.dumps(_info("v3.0", names)))
    for f in range(0, len(eps), per_file):
        merged = {k: np.concatenate([ep[k] for ep in eps[f : f + per_file]]) for k in eps[0]}
        path = root / "data" / "chunk-000" / f"file-{f // per_file:03d}.parquet"
        path.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(_table(merged), path)
    return root


@pytest.mark.parametrize("layout", ["v2.1", "v3.0"])
@pytest.mark.parametrize(
    "names, expected",
    [
        (MOTORS, MOTORS),
        ({"motors": MOTORS}, MOTORS),
        (None, [f"joint_{i}" for i in range(6)]),
    ],
)
def test_both_layouts_and_name_forms(tmp_path, layout, names, expected):
    rng = np.random.default_rng(0)
    eps = _frames(rng)
    root = (write_v21 if layout == "v2.1" else write_v30)(tmp_path / "ds", eps, names)
    log = read_lerobot(root, units="rad")
    assert log.joint_names == tuple(expected)
    np.testing.assert_array_equal(
        log.positions, np.concatenate([e["observation.state"] for e in eps]).astype(np.float64)
    )
    np.testing.assert_array_equal(log.segments, np.repeat(np.arange(4), 30))
    np.testing.assert_array_equal(log.times, np.tile(eps[0]["timestamp"].astype(np.float64), 4))
    act = read_lerobot(root, key="action", units="rad", episodes="1,3")
    np.testing.assert_array_equal(
        act.positions, np.concatenate([eps[1]["action"], eps[3]["action"]]).astype(np.float64)
    )
    assert log.source["format"] == f"lerobot-{layout}"


def test_units_declared_checked_and_converted(tmp_path):
    rng = np.random.default_rng(1)
    eps = _frames(rng, scale=170.0)
    deg = write_v30(tmp_path / "deg", eps)
    truth = read_lerobot(deg, units="deg")
    assert truth.source["units"] == "rad"
    stored = np.concatenate([e["observation.state"] for e in eps]).astype(np.float64)
    np.testing.assert_array_equal(truth.positions, np.deg2rad(stored))
    with pytest.raises(ValueError, match=r"cannot be rad .*declare deg"):
        read_lerobot(deg, units="rad")
    with pytest.raises(ValueError, match=r"declare the units of 'observation.state'"):
        read_lerobot(deg)
    big = write_v21(tmp_path / "big", _frames(rng, n_episodes=1, scale=300.0))
    with pytest.raises(ValueError, match=r"cannot be normalized .*declare deg"):
        read_lerobot(big, units="normalized")
    norm = write_v21(tmp_path / "norm", _frames(rng, n_episodes=1, scale=99.0))
    raw = read_lerobot(norm, units="normalized")
    assert raw.source["units"] == "normalized" and np.abs(raw.positions).max() > 2 * np.pi
    # Forward kinematics of normalised values is refused (no calibration in the dataset).
    with pytest.raises(ValueError, match=r"normalised"):
        read_log(norm, units="normalized", robot="so100")


def test_episodes_out_of_order_and_duplicates(tmp_path):
    rng = np.random.default_rng(2)
    eps = _frames(rng, n_episodes=2, length=10)
    ep = eps[1]
    shuffled = {k: v[[0, 1, 2, 5, 3, 4, 6, 7, 8, 9, 9]] for k, v in ep.items()}  # swap + dup
    root = write_v21(tmp_path / "ds", [eps[0], shuffled])
    log = read_lerobot(root, units="rad", episodes="1")
    assert log.stats["duplicate_stamps"] == 1 and log.stats["out_of_order"] > 0
    np.testing.assert_array_equal(log.positions, ep["observation.state"].astype(np.float64))
    assert (np.diff(log.times) > 0).all()
    assert parse_episodes("0,3-5, 7") == [0, 3, 4, 5, 7]
    with pytest.raises(ValueError, match=r"episodes '3-1'"):
        parse_episodes("3-1")
    with pytest.raises(ValueError, match=r"episode\(s\) \[5\] not in .*episodes 0-1"):
        read_lerobot(root, units="rad", episodes="5")


def test_errors_and_summary(tmp_path):
    rng = np.random.default_rng(3)
    root = write_v30(tmp_path / "ds", _frames(rng))
    with pytest.raises(ValueError, match=r"feature 'obs' is not in .*observation.state, action"):
        read_lerobot(root, key="obs", units="rad")
    with pytest.raises(ValueError, match=r"unknown joint name.*elbow.*shoulder_pan"):
        read_lerobot(root, units="rad", joints=["elbow"])
    info = summary(root)
    assert info == lerobot_summary(root)
    assert info["episodes"] == 4 and info["fps"] == 30 and info["robot_type"] == "so100"
    assert info["features"]["action"]["names"] == MOTORS
    # A truncated parquet file: one clear error.
    (f,) = sorted((root / "data").glob("**/file-001.parquet"))
    f.write_bytes(f.read_bytes()[:100])
    with pytest.raises(ValueError, match=r"cannot read the parquet data") as err:
        read_lerobot(root, units="rad")
    assert "\n" not in str(err.value).strip()
