"""LeRobot datasets (v2.1 and v3.0) to a :class:`JointLog`, with pyarrow alone.

Both layouts keep ``meta/info.json`` (``codebase_version``, ``fps``,
``robot_type``, ``features``). v2.1 stores one parquet file an episode
(``data/chunk-000/episode_000000.parquet``); v3.0 stores many episodes a file
(``data/chunk-000/file-000.parquet``) with an ``episode_index`` column. The
joint names are ``features[key]["names"]`` (a list, or ``{"motors": [...]}``),
``joint_0 ...`` when absent. Arms are stored in radians, degrees or a
normalised -100..100 range depending on the recorder, so the units must be
declared: values that cannot be in the declared unit are refused, degrees are
converted to radians, normalised values are kept as they are (their
calibration is not in the dataset).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ._log import JointLog

__all__ = ["UNITS", "is_lerobot", "lerobot_summary", "parse_episodes", "read_lerobot"]

UNITS = ("rad", "deg", "normalized")
_LIMITS = {"rad": 2 * np.pi, "deg": 360.0, "normalized": 100.0}
_HINT = {
    "rad": "radians lie within +-2*pi",
    "deg": "degrees lie within +-360",
    "normalized": "normalised values lie within -100..100",
}


def is_lerobot(path) -> bool:
    """Whether `path` is a LeRobot dataset folder (it has ``meta/info.json``)."""
    return (Path(path) / "meta" / "info.json").is_file()


def _info(root: Path) -> dict:
    try:
        info = json.loads((root / "meta" / "info.json").read_text())
    except FileNotFoundError:
        raise ValueError(f"{root} is not a LeRobot dataset: no meta/info.json") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ValueError(f"{root}/meta/info.json is not valid JSON (truncated?): {err}") from None
    if not isinstance(info, dict) or "features" not in info:
        raise ValueError(f"{root}/meta/info.json has no 'features': not a LeRobot info file")
    return info


def _version(info: dict) -> str:
    return str(info.get("codebase_version", "")).lstrip("v") or "unknown"


def parse_episodes(text) -> list[int] | None:
    """``"0,3-5"`` -> ``[0, 3, 4, 5]`` (a list of ints passes through; None is every episode)."""
    if text is None:
        return None
    if not isinstance(text, str):
        return sorted({int(e) for e in text})
    out: set[int] = set()
    for part in text.split(","):
        part = part.strip()
        try:
            if "-" in part:
                lo, hi = (int(x) for x in part.split("-", 1))
                if hi < lo:
                    raise ValueError
                out.update(range(lo, hi + 1))
            elif part:
                out.add(int(part))
        except ValueError:
            raise ValueError(
                f"episodes {text!r}: expected indices and ranges such as 0,3-5"
            ) from None
    return sorted(out)


def _names(info: dict, key: str, width: int) -> tuple[str, ...]:
    names = (info["features"].get(key) or {}).get("names")
    if isinstance(names, dict):
        lists = [v for v in names.values() if isinstance(v, list)]
        names = lists[0] if len(lists) == 1 else None
    if isinstance(names, list) and len(names) == 1 and isinstance(names[0], list):
        names = names[0]
    if not isinstance(names, list) or not names:
        return tuple(f"joint_{i}" for i in range(width))
    if len(names) != width:
        raise ValueError(
            f"meta/info.json names {len(names)} values of {key!r} but its rows hold {width}"
        )
    return tuple(str(n) for n in names)


def _files(root: Path) -> list[Path]:
    files = sorted((root / "data").glob("**/*.parquet"))
    if not files:
        raise ValueError(f"{root} has no parquet file under data/")
    return files


def _read(root: Path, key: str, episodes):
    import pyarrow as pa
    import pyarrow.dataset as ds

    columns = [key, "timestamp", "episode_index"]
    try:
        data = ds.dataset([str(f) for f in _files(root)], format="parquet")
        missing = [c for c in columns if c not in data.schema.names]
        if missing:
            raise ValueError(
                f"{root}: the data files have no column {', '.join(map(repr, missing))}; "
                f"their columns are: {', '.join(data.schema.names)}"
            )
        filt = None if episodes is None else ds.field("episode_index").isin(episodes)
        table = data.to_table(columns=columns, filter=filt)
    except (pa.ArrowInvalid, OSError) as err:
        raise ValueError(
            f"{root}: cannot read the parquet data (truncated or corrupt?): {err}"
        ) from None
    return table


def _matrix(column, key: str) -> np.ndarray:
    import pyarrow as pa
    import pyarrow.compute as pc

    arr = column.combine_chunks()
    if pa.types.is_fixed_size_list(arr.type):
        width = arr.type.list_size
    elif pa.types.is_list(arr.type) or pa.types.is_large_list(arr.type):
        lengths = pc.list_value_length(arr).to_numpy(zero_copy_only=False)
        width = int(lengths[0]) if len(lengths) else 0
        if len(lengths) and (lengths != width).any():
            raise ValueError(f"rows of {key!r} have different lengths ({sorted(set(lengths))})")
    else:
        return np.asarray(arr.to_numpy(zero_copy_only=False), dtype=np.float64)[:, None]
    values = arr.flatten().to_numpy(zero_copy_only=False).astype(np.float64)
    return values.reshape(len(arr), width)


def read_lerobot(
    path, *, key: str = "observation.state", units: str | None = None, episodes=None, joints=None
) -> JointLog:
    """Read one feature of a LeRobot dataset (v2.1 or v3.0) as a joint log.

    Parameters
    ----------
    path : str or path-like
        The dataset folder (holding ``meta/info.json`` and ``data/``).
    key : str, default='observation.state'
        The feature (``observation.state`` or ``action``).
    units : {'rad', 'deg', 'normalized'}
        What the values are; required (no guess). Degrees become radians.
    episodes : str or sequence of int, optional
        ``"0,3-5"`` or a list; by default every episode.
    joints : sequence of str, optional
        Keep these joints, in this order.

    Returns
    -------
    JointLog
        Times from the ``timestamp`` column (seconds from each episode's start),
        one segment an episode (``segments`` holds the episode index).
    """
    root = Path(path)
    info = _info(root)
    if key not in info["features"]:
        feats = [k for k, v in info["features"].items() if (v or {}).get("dtype") != "video"]
        raise ValueError(f"feature {key!r} is not in {root}; its features are: {', '.join(feats)}")
    if units not in UNITS:
        raise ValueError(
            f"declare the units of {key!r} in {root}: units= (--units) one of "
            f"{', '.join(UNITS)} (LeRobot arms are stored in any of them, depending on the version)"
        )
    eps = parse_episodes(episodes)
    table = _read(root, key, eps)
    found = np.unique(table.column("episode_index").to_numpy())
    if eps is not None:
        missing = sorted(set(eps) - set(found.tolist()))
        if missing:
            raise ValueError(
                f"episode(s) {missing} not in {root}; it has episodes "
                f"{_ranges(_all_episodes(root))}"
            )
    values = _matrix(table.column(key), key)
    t = table.column("timestamp").to_numpy(zero_copy_only=False).astype(np.float64)
    ep = table.column("episode_index").to_numpy(zero_copy_only=False).astype(np.int64)
    finite = np.isfinite(values)
    if not finite.all():
        raise ValueError(f"{root}: {key!r} holds {np.count_nonzero(~finite)} NaN/inf values")
    peak = float(np.abs(values).max()) if values.size else 0.0
    if peak > _LIMITS[units] * (1 + 1e-9):
        fits = [u for u in UNITS if peak <= _LIMITS[u] * (1 + 1e-9)]
        raise ValueError(
            f"{root}: {key!r} reaches {peak:.6g}, which cannot be {units} ({_HINT[units]}); "
            + (f"declare {' or '.join(fits)}" if fits else "no declared unit fits these values")
        )
    if units == "deg":
        values = np.deg2rad(values)
    names = _names(info, key, values.shape[1])
    order = np.lexsort((t, ep))
    stats = {
        "messages": len(t),
        "out_of_order": int(np.count_nonzero(np.diff(order) != 1)) if len(t) > 1 else 0,
    }
    t, ep, values = t[order], ep[order], values[order]
    keep = np.ones(len(t), dtype=bool)
    keep[1:] = (t[1:] != t[:-1]) | (ep[1:] != ep[:-1])
    # Equal stamps: the frame written last wins (kept at the end of its run by lexsort).
    keep = np.roll(keep, -1) if len(keep) else keep
    if len(keep):
        keep[-1] = True
    stats["duplicate_stamps"] = int(np.count_nonzero(~keep))
    nan = np.full_like(values[keep], np.nan)
    log = JointLog(
        times=t[keep],
        joint_names=names,
        positions=values[keep],
        velocities=nan,
        efforts=nan.copy(),
        segments=ep[keep],
        source={
            "file": str(root),
            "format": f"lerobot-v{_version(info)}",
            "key": key,
            "time": "timestamp",
            "units": "rad" if units != "normalized" else "normalized",
            "declared_units": units,
            "fps": info.get("fps"),
        },
        stats=stats,
    )
    return log if joints is None else log.select(joints)


def _all_episodes(root: Path) -> list[int]:
    import pyarrow.dataset as ds

    data = ds.dataset([str(f) for f in _files(root)], format="parquet")
    return np.unique(data.to_table(columns=["episode_index"]).column(0).to_numpy()).tolist()


def _ranges(values: list[int]) -> str:
    parts, start = [], None
    for i, v in enumerate(values):
        if start is None:
            start = v
        if i + 1 == len(values) or values[i + 1] != v + 1:
            parts.append(str(start) if start == v else f"{start}-{v}")
            start = None
    return ",".join(parts) or "none"


def lerobot_summary(path) -> dict:
    """Version, robot type, fps, episodes and features (with their names) of a dataset."""
    root = Path(path)
    info = _info(root)
    features = {}
    for name, spec in info["features"].items():
        spec = spec or {}
        shape = spec.get("shape")
        width = int(np.prod(shape)) if shape else 0
        entry = {"dtype": spec.get("dtype"), "shape": shape}
        if spec.get("dtype") not in ("video", "image", "string") and width:
            entry["names"] = list(_names(info, name, width))
        features[name] = entry
    episodes = _all_episodes(root)
    return {
        "file": str(root),
        "format": f"lerobot-v{_version(info)}",
        "robot_type": info.get("robot_type"),
        "fps": info.get("fps"),
        "episodes": len(episodes),
        "episode_indices": _ranges(episodes),
        "frames": info.get("total_frames"),
        "features": features,
    }
