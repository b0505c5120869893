import json
import zipfile

import numpy as np
import pytest

from local_procrustes import LocalProcrustes, Procrustes, load
from local_procrustes._serialization import _metadata_digest, array_digest
from local_procrustes.robots import planar_2link


def pairs(n, seed=0):
    """Rows [q, x] of the paper's 2-link pair (0.3/0.25 m -> 0.6/0.2 m, Sec. IV-A)."""
    rng = np.random.default_rng(seed)
    q = rng.uniform([0.0, 0.0], [np.pi / 2, np.pi], size=(n, 2))
    return tuple(np.hstack([q, planar_2link(*links).fk(q)]) for links in ((0.3, 0.25), (0.6, 0.2)))


XS, XT = pairs(200)
XQ, _ = pairs(500, seed=1)


def fitted_models():
    return {
        "pa": Procrustes().fit(XS, XT),
        "lpa_latent": LocalProcrustes(latent_dim=3, n_min=7, random_state=0).fit(XS, XT),
        "lpa_plain": LocalProcrustes(n_min=8, random_state=0).fit(XS, XT),
        "lpa_1d": LocalProcrustes(latent_dim=1, n_min=7, random_state=0).fit(XS, XT[:, 2]),
        "pa_1d": Procrustes().fit(XS, XT[:, 3]),
    }


@pytest.fixture(scope="module")
def models():
    return fitted_models()


@pytest.fixture(scope="module")
def lpa_file(tmp_path_factory, models):
    path = tmp_path_factory.mktemp("models") / "lpa.npz"
    models["lpa_latent"].save(path)
    return path


@pytest.mark.parametrize("name", ["pa", "lpa_latent", "lpa_plain", "lpa_1d", "pa_1d"])
def test_round_trip_is_bit_for_bit(tmp_path, models, name):
    model = models[name]
    path = tmp_path / f"{name}.npz"
    model.save(path)
    for loaded in (load(path), type(model).load(path)):
        assert type(loaded) is type(model)
        assert loaded.get_params() == model.get_params()
        np.testing.assert_array_equal(loaded.predict(XQ), model.predict(XQ))
        if isinstance(model, LocalProcrustes):
            np.testing.assert_array_equal(loaded.score_samples(XQ), model.score_samples(XQ))
            np.testing.assert_array_equal(loaded.responsibilities(XQ), model.responsibilities(XQ))
            np.testing.assert_array_equal(loaded.labels_, model.labels_)
            assert loaded.n_clusters_ == model.n_clusters_
            assert loaded.n_dropped_components_ == model.n_dropped_components_
            # the rebuilt scikit-learn objects work on their own
            if model.pca_ is not None:
                np.testing.assert_array_equal(loaded.pca_.transform(XS), model.pca_.transform(XS))
                for name in ("components_", "mean_", "explained_variance_"):
                    np.testing.assert_array_equal(
                        getattr(loaded.pca_target_, name), getattr(model.pca_target_, name)
                    )
            Z = XS if model.pca_ is None else model.pca_.transform(XS)
            np.testing.assert_array_equal(loaded.gmm_.predict(Z), model.gmm_.predict(Z))


def test_saving_an_unfitted_model_fails(tmp_path):
    from sklearn.exceptions import NotFittedError

    with pytest.raises(NotFittedError):
        LocalProcrustes().save(tmp_path / "x.npz")


# -- malformed files (issue section 4) -------------------------------------------------
def rewrite(path, out, *, metadata=None, arrays=None, extra=None, resign=True):
    """Copy a model file, editing its metadata and arrays."""
    with np.load(path, allow_pickle=False) as archive:
        content = {key: archive[key] for key in archive.files}
    meta = json.loads(content.pop("__metadata__").tobytes().decode())
    if metadata:
        meta.update(metadata)
    if arrays:
        content.update(arrays)
    if resign and "digest" in meta:
        # a deliberate edit: record the new arrays and sign again, so that the checks
        # after the digests are exercised
        meta["arrays"] = {
            k: {"dtype": v.dtype.str, "shape": list(v.shape), "sha256": array_digest(v)}
            for k, v in {**content, **(extra or {})}.items()
            if v.dtype.kind in "biuf"
        }
        meta["digest"] = _metadata_digest(meta)
    blob = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    np.savez(out, __metadata__=blob, **content, **(extra or {}))
    return out


class _Trap:
    """Unpickling this would create the file `marker`."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        import pathlib

        return (pathlib.Path.touch, (pathlib.Path(self.marker),))


def test_corrupt_file(tmp_path):
    path = tmp_path / "corrupt.npz"
    path.write_bytes(b"this is not a model" * 10)
    with pytest.raises(ValueError, match="not a local-procrustes model file"):
        load(path)


def test_corrupt_member(tmp_path, lpa_file):
    data = bytearray(lpa_file.read_bytes())
    # flip bytes in the middle of the archive (inside a member's payload)
    for i in range(len(data) // 2, len(data) // 2 + 64):
        data[i] ^= 0xFF
    path = tmp_path / "flipped.npz"
    path.write_bytes(bytes(data))
    with pytest.raises(ValueError, match=r"corrupt|truncated|not a local-procrustes|inconsistent"):
        load(path)


def test_truncated_file(tmp_path, lpa_file):
    data = lpa_file.read_bytes()
    path = tmp_path / "truncated.npz"
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match=r"corrupt|truncated|not a local-procrustes"):
        load(path)


def test_wrong_format_version(tmp_path, lpa_file):
    path = rewrite(lpa_file, tmp_path / "v99.npz", metadata={"format_version": 99})
    with pytest.raises(ValueError, match="format version 99"):
        load(path)


def test_wrong_class(lpa_file):
    with pytest.raises(ValueError, match="holds a LocalProcrustes model, not a Procrustes"):
        Procrustes.load(lpa_file)


def test_unknown_class(tmp_path, lpa_file):
    path = rewrite(lpa_file, tmp_path / "evil.npz", metadata={"class": "os.system"})
    with pytest.raises(ValueError, match=r"unknown model class 'os\.system'"):
        load(path)


def test_pickle_bearing_file_executes_nothing(tmp_path, lpa_file):
    marker = tmp_path / "pwned"
    trap = np.empty(1, dtype=object)
    trap[0] = _Trap(marker)
    path = rewrite(lpa_file, tmp_path / "pickle.npz", extra={"trap": trap})
    # sanity: the archive really holds a pickle that would create the marker
    with zipfile.ZipFile(path) as archive:
        assert "trap.npy" in archive.namelist()
    with pytest.raises(ValueError, match="pickle"):
        load(path)
    with pytest.raises(ValueError, match="pickle"):
        LocalProcrustes.load(path)
    assert not marker.exists()


def test_inconsistent_arrays(tmp_path, lpa_file, models):
    K = models["lpa_latent"].n_clusters_
    path = rewrite(lpa_file, tmp_path / "bad.npz", arrays={"coef_": np.zeros((K + 1, 4, 4))})
    with pytest.raises(ValueError, match="inconsistent LocalProcrustes"):
        load(path)
    path = rewrite(lpa_file, tmp_path / "missing.npz", metadata={"state": {}})
    with pytest.raises(ValueError, match="inconsistent LocalProcrustes"):
        load(path)


def test_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError):
        load(tmp_path / "nothing.npz")
