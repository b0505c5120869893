"""The baselines study (``experiments/baselines/``): its estimators, LPA variants, rows, bench."""

import dataclasses
import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest
from sklearn.linear_model import LinearRegression

from local_procrustes import LocalProcrustes, Procrustes
from local_procrustes.experiments import baselines as exp
from local_procrustes.experiments.baselines import (
    CV_SHRINKAGES,
    LEARNERS,
    MAPPINGS,
    GMRRegressor,
    SharedSpaceLocalProcrustes,
    ShrunkLocalProcrustes,
    make_learner,
    make_mapping,
)

ROOT = Path(__file__).resolve().parents[2]

# GP and MLP optimisers warn about convergence on the tiny data sets; the results are checked.
pytestmark = pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")


def _affine_data(seed=0, n=80, d_in=3, d_out=2):
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(n, d_in))
    A = rng.normal(size=(d_out, d_in))
    b = rng.normal(size=d_out)
    return X, X @ A.T + b, A, b


def _piecewise_data(seed=0, n=200):
    # Two affine pieces split on the first ("joint") column.
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, size=(n, 3))
    Y = np.column_stack([X[:, 0], np.abs(X[:, 0]) + X[:, 1], X[:, 2]])
    return X, Y


# -- estimators ---------------------------------------------------------------------------------


def test_gmr_with_one_component_is_linear_regression():
    # The conditional mean of one joint Gaussian is the least-squares affine map.
    X, Y, _, _ = _affine_data()
    Y = Y + np.random.default_rng(1).normal(scale=0.1, size=Y.shape)
    gmr = GMRRegressor(n_components=1, reg_covar=1e-12, random_state=0).fit(X, Y)
    Xq = np.random.default_rng(2).normal(size=(20, 3))
    ref = LinearRegression().fit(X, Y).predict(Xq)
    np.testing.assert_allclose(gmr.predict(Xq), ref, atol=1e-6)


def test_gmr_auto_components_and_1d_target():
    X, Y = _piecewise_data()
    gmr = GMRRegressor(random_state=0).fit(X, Y[:, 1])
    # A kink (|x0|) in the joint density: the BIC prefers more than one Gaussian.
    assert gmr.mixture_.n_components > 1
    assert gmr.predict(X[:5]).shape == (5,)
    with pytest.raises(ValueError, match="features"):
        gmr.predict(X[:, :2])


def test_gmr_passes_sklearn_estimator_checks():
    from sklearn.utils.estimator_checks import check_estimator

    failed = [
        r["check_name"]
        for r in check_estimator(GMRRegressor(random_state=0), on_fail=None)
        if r["status"] == "failed"
    ]
    assert failed == []


def test_shrunk_lpa_interpolates_between_lpa_and_pa():
    X, Y = _piecewise_data()
    opts = {"c_min": 1e-6, "n_min": 10, "random_state": 0}
    lpa = LocalProcrustes(**opts).fit(X, Y)
    none = ShrunkLocalProcrustes(LocalProcrustes(**opts), shrinkage=0.0).fit(X, Y)
    full = ShrunkLocalProcrustes(LocalProcrustes(**opts), shrinkage=1e15).fit(X, Y)
    pa = Procrustes().fit(X, Y)
    Xq = np.random.default_rng(6).uniform(-1, 1, size=(50, 3))
    assert lpa.n_clusters_ > 1
    np.testing.assert_allclose(none.predict(Xq), lpa.predict(Xq), atol=1e-12)
    # Weights N_k / (N_k + 1e15) are ~1e-13: the blend is the global PA to rounding.
    np.testing.assert_allclose(full.predict(Xq), pa.predict(Xq), atol=1e-9)


def test_fixed_shrinkage_is_the_lpa_option():
    # The wrapper only adds the CV choice; a number is LocalProcrustes(shrinkage=...).
    X, Y = _piecewise_data()
    opts = {"c_min": 1e-6, "n_min": 10, "random_state": 0}
    proto = ShrunkLocalProcrustes(LocalProcrustes(**opts), shrinkage=5.0).fit(X, Y)
    option = LocalProcrustes(**opts, shrinkage=5.0).fit(X, Y)
    np.testing.assert_array_equal(proto.estimator_.coef_, option.coef_)
    np.testing.assert_array_equal(proto.estimator_.intercept_, option.intercept_)
    counts = np.bincount(option.labels_, minlength=option.n_clusters_)
    np.testing.assert_array_equal(proto.shrink_weights_, counts / (counts + 5.0))


def test_cv_keeps_exact_local_maps_unshrunk():
    # Two exact affine pieces 8 apart: the local maps are exact, so any blend
    # with the global PA only adds error, and the CV must choose 0.
    rng = np.random.default_rng(0)
    piece = rng.integers(0, 2, size=200)
    X = np.array([[-4.0, 0.0], [4.0, 0.0]])[piece] + rng.uniform(-1, 1, size=(200, 2))
    A = np.array([[[2.0, 0.5], [-0.3, 1.0]], [[0.0, -1.0], [1.5, 0.2]]])
    Y = np.einsum("nij,nj->ni", A[piece], X) + np.array([[1.0, -2.0], [-3.0, 0.5]])[piece]
    est = ShrunkLocalProcrustes(LocalProcrustes(c_min=1e-8, n_min=10, random_state=0)).fit(X, Y)
    assert est.n_clusters_ >= 2
    assert est.shrinkage_ == 0.0
    np.testing.assert_array_equal(est.shrink_weights_, np.ones(est.n_clusters_))


def test_cv_shrinks_noise_fitting_maps_fully():
    # A globally affine map plus noise, cut into many small clusters (c_min = 0):
    # the local maps fit noise and the global PA is the truth, so the CV must
    # take the largest candidate pseudo-count.
    rng = np.random.default_rng(1)
    X = rng.normal(size=(200, 3))
    Y = X @ rng.normal(size=(3, 3)) + rng.normal(scale=0.3, size=(200, 3))
    est = ShrunkLocalProcrustes(LocalProcrustes(c_min=0.0, n_min=6, random_state=0)).fit(X, Y)
    assert est.n_clusters_ > 5
    assert est.shrinkage_ == max(CV_SHRINKAGES)
    # The fitted LPA is LocalProcrustes(shrinkage=50) and cannot stream.
    assert est.estimator_.shrinkage == max(CV_SHRINKAGES)
    with pytest.raises(ValueError, match="partial_fit does not support shrinkage"):
        est.estimator_.partial_fit(X, Y)


def test_shrunk_lpa_rejects_bad_shrinkage_and_estimators():
    X, Y = _piecewise_data(n=60)
    with pytest.raises(ValueError, match="shrinkage"):
        ShrunkLocalProcrustes(LocalProcrustes(n_min=6), shrinkage=-1.0).fit(X, Y)
    with pytest.raises(ValueError, match="shrinkage"):
        ShrunkLocalProcrustes(LocalProcrustes(n_min=6), shrinkage="loo").fit(X, Y)
    with pytest.raises(TypeError, match="LocalProcrustes"):
        ShrunkLocalProcrustes(Procrustes()).fit(X, Y)


@pytest.mark.parametrize("space", ["joints", "standardized"])
def test_shared_space_lpa_fits_piecewise_map(space):
    X, Y = _piecewise_data()
    est = SharedSpaceLocalProcrustes(
        space=space, n_joints=1, c_min=1e-3, n_min=10, random_state=0
    ).fit(X, Y)
    pa_err = np.sqrt(np.mean((Procrustes().fit(X, Y).predict(X) - Y) ** 2))
    err = np.sqrt(np.mean((est.predict(X) - Y) ** 2))
    assert est.n_clusters_ >= 2
    assert err < 0.5 * pa_err
    if space == "joints":
        np.testing.assert_array_equal(est.projection_components_, [[1.0, 0.0, 0.0]])


def test_shared_space_lpa_with_infinite_c_min_is_pa():
    X, Y = _piecewise_data()
    est = SharedSpaceLocalProcrustes(n_joints=1, c_min=math.inf, n_min=10).fit(X, Y)
    assert est.n_clusters_ == 1
    np.testing.assert_allclose(est.predict(X), Procrustes().fit(X, Y).predict(X), atol=1e-9)


def test_shared_space_lpa_needs_n_joints():
    X, Y = _piecewise_data()
    with pytest.raises(TypeError, match="n_joints"):
        SharedSpaceLocalProcrustes(space="joints", n_min=10).fit(X, Y)
    with pytest.raises(ValueError, match="space"):
        SharedSpaceLocalProcrustes(space="latent", n_joints=1, n_min=10).fit(X, Y)


@pytest.mark.parametrize("name", MAPPINGS)
def test_every_mapping_fits_and_predicts(name):
    X, Y = _piecewise_data(n=60)
    est = make_mapping(name, n_features=3, random_state=0, n_min=6)
    out = est.fit(X, Y).predict(X[:7])
    assert out.shape == (7, 3) and np.all(np.isfinite(out))


@pytest.mark.parametrize("name", LEARNERS)
def test_every_learner_fits_and_predicts(name):
    rng = np.random.default_rng(7)
    theta = rng.uniform(0, 1, size=(40, 2))
    x = np.column_stack([np.cos(theta.sum(axis=1)), np.sin(theta[:, 0])])
    est = make_learner(name, n_features=2, random_state=0)
    assert est.fit(theta, x).predict(theta[:5]).shape == (5, 2)


def test_factories_reject_unknown_names():
    with pytest.raises(ValueError, match="name"):
        make_mapping("svm", n_features=2)
    with pytest.raises(ValueError, match="name"):
        make_learner("svm", n_features=2)


# -- the experiment and the benchmark ------------------------------------------------------------


def test_samples_to_target_interpolates_log_log():
    n = np.array([10, 100, 1000])
    e = np.array([1.0, 0.1, 0.01])
    assert exp.samples_to_target(n, e, 0.1) == pytest.approx(100)
    assert exp.samples_to_target(n, e, np.sqrt(0.1)) == pytest.approx(np.sqrt(10) * 10)
    assert exp.samples_to_target(n, e, 2.0) == 10
    assert math.isnan(exp.samples_to_target(n, e, 1e-3))


@pytest.fixture(scope="module")
def tiny_rows():
    return exp.run(exp.SCALES["tiny"], 0)


def test_tiny_run_has_every_kind_of_row(tiny_rows):
    kinds = {r["kind"] for r in tiny_rows}
    assert kinds == {"mapping", "model", "truth"}
    methods = {r["method"] for r in tiny_rows if r["kind"] == "model"}
    assert set(exp.MODEL_METHODS) <= methods
    assert {r["method"] for r in tiny_rows if r["kind"] == "mapping"} == set(
        exp.SCALES["tiny"].mappings
    )
    cfg = exp.SCALES["tiny"]
    for r in tiny_rows:
        assert np.isfinite(r["rmse"])
        # A success rate is a share of points (< 1 cm): of the transferred pool for
        # a mapping, of the test set for a model.
        n = cfg.n_source if r["kind"] == "mapping" else cfg.n_test
        assert r["success_rate"] * n == pytest.approx(round(r["success_rate"] * n), abs=1e-9)
        assert "fit_time" not in r  # rows depend on the seed only


def test_run_is_deterministic():
    cfg = dataclasses.replace(
        exp.SCALES["tiny"], mappings=("pa", "lpa_shrunk"), learners=("knn",), truth=False
    )
    assert exp.run(cfg, 3) == exp.run(cfg, 3)


def test_tables_figures_and_claims_from_rows(tiny_rows, tmp_path):
    # Rows as read back from a CSV: every cell a string.
    rows = [{k: "" if v is None else str(v) for k, v in r.items()} for r in tiny_rows]
    text = exp.tables(rows)
    assert "mapping end-effector RMSE" in text and "Target samples N needed" in text
    paths = exp.figures(rows, None, tmp_path)
    assert len(paths) == 3 and all(Path(p).stat().st_size > 0 for p in paths)
    assert all(c.holds in (True, False, None) for c in exp.claims(rows))


def test_arm_pairs_have_matching_shapes():
    for arm in exp.ARMS:
        source, target, opts = exp.arm_pair(arm)
        assert source.n_joints == target.n_joints
        assert opts["n_min"] >= source.n_joints + source.n_outputs
    source, target, _ = exp.arm_pair("6dof")
    q = source.sample(5, random_state=0)
    assert not np.allclose(source.fk(q), target.fk(q))
    with pytest.raises(ValueError, match="arm"):
        exp.arm_pair("7dof")


def _bench_module():
    spec = importlib.util.spec_from_file_location(
        "bench_baselines", ROOT / "bench" / "bench_baselines.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_bench_script_end_to_end_at_tiny_scale(tmp_path, monkeypatch):
    bench = _bench_module()
    assert {name.split("_")[0] for name, _, _ in bench.tasks(quick=True)} == set(exp.ARMS)
    tiny = dataclasses.replace(exp.SCALES["tiny"], learners=("knn",), timings=True)
    noisy = dataclasses.replace(tiny, noise=0.002, mappings=("pa", "lpa"))
    monkeypatch.setattr(
        bench, "tasks", lambda quick: [("2link_clean_0", tiny, 0), ("2link_noisy_0", noisy, 0)]
    )
    assert bench.main(["--quick", "--jobs", "1", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "rows.csv").exists() and (tmp_path / "tables.md").exists()
    assert len(list(tmp_path.glob("baselines_*.png"))) == 6
    # A second call resumes from the saved tasks.
    assert bench.main(["--quick", "--collect", "--out", str(tmp_path)]) == 0


def test_bench_cache_key_follows_the_configuration(tmp_path):
    # A changed configuration must not reuse the rows saved for another one.
    bench = _bench_module()
    tiny = exp.SCALES["tiny"]
    path = bench.part_path(tmp_path, "2link_clean_0", tiny, 0)
    assert path == bench.part_path(tmp_path, "2link_clean_0", tiny, 0)
    assert path != bench.part_path(tmp_path, "2link_clean_0", tiny, 1)
    other = dataclasses.replace(tiny, shrinkage=5.0)
    assert path != bench.part_path(tmp_path, "2link_clean_0", other, 0)


def test_lpa_reproduce_baselines_tiny(tmp_path):
    from local_procrustes.cli import main

    argv = ["reproduce", "baselines", "--scale", "tiny", "--quiet", "--jobs", "1"]
    assert main([*argv, "--out", str(tmp_path)]) == 0
    assert (tmp_path / "baselines" / "report.md").exists()
