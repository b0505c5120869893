"""The model file format: content digests, damage detection, legacy files, file modes."""

import io
import json
import os
import stat
import time
import zipfile

import numpy as np
import pytest

from local_procrustes import LWPR, LocalProcrustes, Procrustes, load
from local_procrustes._serialization import FORMAT_VERSION, array_digest
from local_procrustes.io import model_classes, write_table
from local_procrustes.runner import atomic_save_npz, atomic_write_text

RNG = np.random.default_rng(0)
Q = RNG.uniform([0.0, 0.0], [np.pi / 2, np.pi], size=(120, 2))


def arm(l1, l2):
    return np.column_stack(
        [
            Q,
            l1 * np.cos(Q[:, 0]) + l2 * np.cos(Q.sum(1)),
            l1 * np.sin(Q[:, 0]) + l2 * np.sin(Q.sum(1)),
        ]
    )


XS, XT = arm(0.3, 0.25), arm(0.6, 0.2)


def _factories():
    """Class name -> (unfitted estimator, X, Y) for every class :func:`load` knows."""
    from local_procrustes.mappings.auto import AutoMapping
    from local_procrustes.mappings.chain import ChainMapping
    from local_procrustes.mappings.gp import LocalGPMapping
    from local_procrustes.models.identified import IdentifiedDynamics
    from local_procrustes.models.target import TargetModel

    return {
        "Procrustes": (Procrustes(), XS, XT),
        "LocalProcrustes": (LocalProcrustes(latent_dim=3, n_min=7, random_state=0), XS, XT),
        "LWPR": (LWPR(random_state=0), Q, XS[:, 2:]),
        "LocalGPMapping": (LocalGPMapping(random_state=0), XS, XT),
        "AutoMapping": (AutoMapping(random_state=0), XS, XT),
        "ChainMapping": (ChainMapping("ur5", random_state=0), *_ur_pairs()),
        "TargetModel": (TargetModel(random_state=0), Q, XT[:, 2:]),
        "IdentifiedDynamics": (IdentifiedDynamics("ur5", random_state=0), *_ur5_dynamics()),
    }


def _ur5_dynamics(n=40):
    """States [q, qd, qdd] of a UR5 and their torques under its description (Pinocchio)."""
    from local_procrustes.robots.dynamics import ArmDynamics

    arm = ArmDynamics("ur5")
    rng = np.random.default_rng(5)
    X = rng.uniform(-1.0, 1.0, size=(n, 3 * arm.n_joints))
    nj = arm.n_joints
    return X, arm.inverse_dynamics(X[:, :nj], X[:, nj : 2 * nj], X[:, 2 * nj :])


def _ur_pairs(n=30):
    """Rows [q, x, y, z] of a UR5 and a UR10 given the same joint angles (a chain's rows)."""
    from local_procrustes.robots import load_description

    q = np.random.default_rng(3).uniform(-1.5, 1.5, size=(n, 6))
    ur5, ur10 = load_description("ur5"), load_description("ur10")
    return np.column_stack([q, ur5.fk(q)]), np.column_stack([q, ur10.fk(q)])


def _models(names=None):
    """One fitted model of every class with save(), and the input it predicts from."""
    factories = _factories()
    return {
        name: (est.fit(X, Y), X)
        for name, (est, X, Y) in factories.items()
        if names is None or name in names
    }


def _loadable() -> list[str]:
    """The classes io.load knows from the modules below it (goal babbling's, above io in the
    layers, register when local_procrustes.babbling is imported: their own tests cover them)."""
    return sorted(
        name
        for name, cls in model_classes().items()
        if not cls.__module__.startswith("local_procrustes.babbling")
    )


def test_every_loadable_class_is_fuzzed():
    # a new estimator with save() must be registered in io and get a factory here
    assert set(_factories()) == set(_loadable())


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    folder = tmp_path_factory.mktemp("saved")
    out = {}
    for name, (model, X) in _models().items():
        path = folder / f"{name}.npz"
        model.save(path)
        out[name] = (path, model.predict(X), X)
    return out


def members(path):
    with zipfile.ZipFile(path) as archive:
        return {info.filename: archive.read(info) for info in archive.infolist()}


def write_members(path, content):
    """An archive of `content` written with fresh, valid zip CRCs."""
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_STORED) as archive:
        for name, data in content.items():
            archive.writestr(name, data)
    return path


def npy_bytes(arr):
    buffer = io.BytesIO()
    np.save(buffer, arr, allow_pickle=False)
    return buffer.getvalue()


def metadata_of(path):
    blob = np.load(io.BytesIO(members(path)["__metadata__.npy"]), allow_pickle=False)
    return json.loads(blob.tobytes())


def with_metadata(content, meta_text: bytes):
    return {**content, "__metadata__.npy": npy_bytes(np.frombuffer(meta_text, dtype=np.uint8))}


# -- the digests ----------------------------------------------------------------------
def test_every_array_has_a_digest_and_the_metadata_one(saved):
    path, _, _ = saved["LocalProcrustes"]
    meta = metadata_of(path)
    assert meta["format_version"] == FORMAT_VERSION == 2
    with np.load(path, allow_pickle=False) as archive:
        arrays = {k: archive[k] for k in archive.files if k != "__metadata__"}
    assert set(meta["arrays"]) == set(arrays)
    for key, arr in arrays.items():
        assert meta["arrays"][key] == {
            "dtype": arr.dtype.str,
            "shape": list(arr.shape),
            "sha256": array_digest(arr),
        }
    assert len(meta["digest"]) == 64


def test_member_rewritten_with_a_valid_crc_is_damaged(saved, tmp_path):
    path, _, _ = saved["LocalProcrustes"]
    content = members(path)
    coef = np.load(io.BytesIO(content["coef_.npy"]), allow_pickle=False)
    changed = coef.copy()
    changed.flat[0] += 1e-9  # a change no structural check can see
    out = write_members(tmp_path / "m.npz", {**content, "coef_.npy": npy_bytes(changed)})
    with pytest.raises(ValueError, match=r"damaged model file \(array 'coef_' does not match"):
        load(out)


def test_metadata_edits_are_damage(saved, tmp_path):
    path, _, _ = saved["Procrustes"]
    content = members(path)
    meta = metadata_of(path)
    meta["params"]["shared_dim"] = 2  # valid JSON, a valid parameter: only the digest tells
    out = write_members(tmp_path / "j.npz", with_metadata(content, json.dumps(meta).encode()))
    with pytest.raises(ValueError, match=r"damaged model file.*metadata does not match its digest"):
        load(out)
    bad = write_members(tmp_path / "b.npz", with_metadata(content, b'{"format": "local-pro'))
    with pytest.raises(ValueError, match=r"damaged model file.*unreadable metadata"):
        load(bad)
    del meta["digest"]
    out = write_members(tmp_path / "n.npz", with_metadata(content, json.dumps(meta).encode()))
    with pytest.raises(ValueError, match=r"damaged model file.*no digests"):
        load(out)


def test_missing_and_extra_members_are_damage(saved, tmp_path):
    path, _, _ = saved["Procrustes"]
    content = members(path)
    victim = next(name for name in content if name != "__metadata__.npy")
    out = write_members(tmp_path / "m.npz", {k: v for k, v in content.items() if k != victim})
    with pytest.raises(ValueError, match=r"damaged model file \(members missing"):
        load(out)
    out = write_members(tmp_path / "e.npz", {**content, "x.npy": npy_bytes(np.zeros(2))})
    with pytest.raises(ValueError, match=r"damaged model file.*unexpected \['x'\]"):
        load(out)


def test_truncated_archive_is_damage(saved, tmp_path):
    path, _, _ = saved["LWPR"]
    data = path.read_bytes()
    out = tmp_path / "t.npz"
    out.write_bytes(data[: len(data) - 30])
    with pytest.raises(ValueError, match="damaged model file"):
        load(out)


def test_huge_shape_in_a_member_header_allocates_nothing(saved, tmp_path):
    path, _, _ = saved["Procrustes"]
    content = members(path)
    victim = next(name for name in content if name != "__metadata__.npy")
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {"descr": "<f8", "fortran_order": False, "shape": (10**15,)}
    )
    out = write_members(
        tmp_path / "h.npz", {**content, victim: b"\x93NUMPY\x01\x00" + header.getvalue()[8:]}
    )
    with pytest.raises(ValueError, match=r"damaged model file.*does not hold the"):
        load(out)


def test_format_1_files_without_digests_still_load(saved, tmp_path):
    for name, (path, expected, X) in saved.items():
        content = members(path)
        meta = metadata_of(path)
        del meta["arrays"], meta["digest"]
        meta["format_version"] = 1
        out = write_members(
            tmp_path / f"{name}_v1.npz", with_metadata(content, json.dumps(meta).encode())
        )
        np.testing.assert_array_equal(load(out).predict(X), expected)


# -- the fuzz test: seeded random corruptions of real files of every class -------------
def _corruptions(data: bytes, content: dict, rng: np.random.Generator):
    """(kind, bytes of a damaged file) pairs: bit flips, truncations, rewrites, JSON edits."""
    out = []
    for _ in range(80):
        flipped = bytearray(data)
        for pos in rng.integers(0, len(data), size=rng.integers(1, 4)):
            flipped[pos] ^= 1 << int(rng.integers(0, 8))
        out.append(("flip", bytes(flipped)))
    for cut in rng.integers(0, len(data), size=20):
        out.append(("truncate", data[:cut]))
    names = [n for n in content if n != "__metadata__.npy"]
    for _ in range(30):
        name = names[int(rng.integers(len(names)))]
        member = bytearray(content[name])
        pos = int(rng.integers(0, len(member)))
        member[pos] ^= 1 << int(rng.integers(0, 8))
        out.append(("member", _zip({**content, name: bytes(member)})))
    meta = json.loads(np.load(io.BytesIO(content["__metadata__.npy"])).tobytes())
    text = json.dumps(meta)
    for _ in range(8):
        edited = json.loads(text)
        section = edited[["params", "state"][int(rng.integers(2))]] or edited
        key = sorted(section)[int(rng.integers(len(section)))]
        value = section[key]
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            section[key] = value + 1
        else:  # always a change: a no-op edit is not a corruption
            section[key] = 0 if value is None else None
        out.append(("json", _zip(with_metadata(content, json.dumps(edited).encode()))))
        pos = int(rng.integers(0, len(text)))
        # an inserted character always changes the text: invalid JSON, or other content
        garbled = (text[:pos] + '}{,"'[int(rng.integers(4))] + text[pos:]).encode()
        out.append(("json-text", _zip(with_metadata(content, garbled))))
    return out


def _zip(content):
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_STORED) as archive:
        for name, data in content.items():
            archive.writestr(name, data)
    return buffer.getvalue()


@pytest.mark.parametrize("name", _loadable())
def test_fuzz_every_corruption_is_refused_or_harmless(saved, tmp_path, name):
    path, expected, X = saved[name]
    data, content = path.read_bytes(), members(path)
    rng = np.random.default_rng(16)
    started, kinds = time.perf_counter(), {}
    for i, (kind, damaged) in enumerate(_corruptions(data, content, rng)):
        out = tmp_path / f"{i}.npz"
        out.write_bytes(damaged)
        try:
            model = load(out)
        except ValueError as err:
            # a damaged file, or one whose damage turned it into something else entirely
            assert any(
                phrase in str(err)
                for phrase in (
                    "damaged model file",
                    "not a local-procrustes model",
                    "format version",
                )
            ), (kind, str(err))
            kinds[kind] = kinds.get(kind, 0) + 1
            continue
        # loaded: the damage touched nothing that matters (e.g. a zip timestamp)
        np.testing.assert_array_equal(model.predict(X), expected, err_msg=kind)
    # every edit of the metadata changes it, and is caught (a flipped bit in a member may
    # land in its header's padding and change nothing; then the predictions above agree)
    assert kinds.get("json", 0) == 8 and kinds.get("json-text", 0) == 8, kinds
    assert kinds.get("member", 0) >= 25, kinds
    assert time.perf_counter() - started < 10


# -- files the writers create ----------------------------------------------------------
@pytest.fixture
def umask():
    previous = os.umask(0o022)

    def set_mask(mask):
        os.umask(mask)

    yield set_mask
    os.umask(previous)


@pytest.mark.parametrize("mask", [0o022, 0o002, 0o077])
def test_written_files_honour_the_umask(tmp_path, umask, mask):
    umask(mask)
    model, _ = _models(["Procrustes"])["Procrustes"]
    writers = {
        "model.npz": lambda p: model.save(p),
        "table.csv": lambda p: write_table(p, np.eye(2), ["a", "b"]),
        "table.npy": lambda p: write_table(p, np.eye(2), ["a", "b"]),
        "rows.txt": lambda p: atomic_write_text(p, "hello\n"),
        "cache.npz": lambda p: atomic_save_npz(p, {"x": np.zeros(3)}),
    }
    for name, write in writers.items():
        write(tmp_path / name)
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o666 & ~mask, name


def test_an_output_path_that_is_a_directory_is_named(tmp_path):
    model, _ = _models(["Procrustes"])["Procrustes"]
    folder = tmp_path / "models"
    folder.mkdir()
    for write in (
        lambda: model.save(folder),
        lambda: write_table(folder, np.eye(2), ["a", "b"]),
        lambda: atomic_write_text(folder, "x"),
    ):
        with pytest.raises(IsADirectoryError, match=f"{folder} is a directory") as info:
            write()
        assert ".tmp" not in str(info.value)
    assert list(folder.iterdir()) == []
