"""One run of the baselines study: every mapping and model on one arm pair and seed."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ...local import LocalProcrustes
from ...models import FeatureTransferRegressor, ResidualRegressor, make_gp
from ...transfer import SUCCESS_THRESHOLD, mapping_scores, model_scores
from .._common import sub_seeds
from .config import Config, arm_pair
from .estimators import make_learner, make_mapping
from .variants import SharedSpaceLocalProcrustes, ShrunkLocalProcrustes


def _noisy(Z: np.ndarray, n_joints: int, noise: float, rng: np.random.Generator) -> np.ndarray:
    if noise <= 0:
        return Z
    Z = Z.copy()
    Z[:, n_joints:] += rng.normal(scale=noise, size=Z[:, n_joints:].shape)
    return Z


def _timed_fit(est, X, Y):
    start = time.perf_counter()
    est.fit(X, Y)
    return est, time.perf_counter() - start


def _timed_predict(est, X):
    start = time.perf_counter()
    out = np.asarray(est.predict(X), dtype=float)
    return out, time.perf_counter() - start


def _mapping(name: str, n_features: int, n_joints: int, config: Config, lpa, seed: int):
    if name == "lpa_shrunk":
        return ShrunkLocalProcrustes(
            LocalProcrustes(random_state=seed, **lpa), shrinkage=config.shrinkage
        )
    if name == "lpa_joint":
        return SharedSpaceLocalProcrustes(
            space="joints", n_joints=n_joints, n_min=lpa["n_min"], random_state=seed
        )
    if name == "lpa_std":
        return SharedSpaceLocalProcrustes(
            space="standardized",
            latent_dim=lpa.get("latent_dim"),
            n_min=lpa["n_min"],
            random_state=seed,
        )
    if name in ("lpa", "lpa_paper"):
        return make_mapping(name, n_features=n_features, random_state=seed, **lpa)
    return make_mapping(
        name, n_features=n_features, random_state=seed, gp_restarts=config.gp_restarts
    )


class _DirectTransfer:
    """``theta -> mapping([theta, x_source(theta)])``: the transferred model without a learner."""

    def __init__(self, mapping, source_fk, n_joints: int):
        self.mapping, self.source_fk, self.n_joints = mapping, source_fk, n_joints

    def predict(self, theta):
        Z = np.hstack([theta, self.source_fk(theta)])
        return np.asarray(self.mapping.predict(Z))[:, self.n_joints :]


def run(config: Config, seed: int) -> list[dict[str, Any]]:
    """One run (seed) of the comparison on every arm; see the module docstring for the rows."""
    rows: list[dict[str, Any]] = []
    for i, arm in enumerate(config.arms):
        rows.extend(_run_arm(config, arm, sub_seeds(seed, len(config.arms))[i]))
    if not config.timings:
        for row in rows:
            row.pop("fit_time")
            row.pop("predict_time")
    return rows


def _run_arm(config: Config, arm: str, seed: int) -> list[dict[str, Any]]:
    from ...datasets import paired_samples

    source, target, lpa_options = arm_pair(arm)
    nj = target.n_joints
    rng = np.random.default_rng(seed)
    base = {"arm": arm, "noise": float(config.noise)}
    rows: list[dict[str, Any]] = []

    def add(**row):
        rows.append({**base, "n_clusters": None, "fit_time": np.nan, "predict_time": np.nan, **row})

    def source_fk(theta):
        return np.asarray(source.fk(theta), dtype=float).reshape(theta.shape[0], -1)

    # The source pool (to transfer) with the target's true rows at the same joints.
    Zs_pool, Zt_pool = paired_samples(source, target, config.n_source, random_state=rng)
    Zs_pool = _noisy(Zs_pool, nj, config.noise, rng)
    Z_test_s, Z_test = paired_samples(source, target, config.n_test, random_state=rng)
    del Z_test_s
    theta_test, x_test = Z_test[:, :nj], Z_test[:, nj:]
    width = Zs_pool.shape[1]

    def fit_model(learner_name, theta, x, method, n_train, n_feat=nj):
        est = make_learner(
            learner_name, n_features=n_feat, random_state=seed, gp_restarts=config.gp_restarts
        )
        est, t_fit = _timed_fit(est, theta, x)
        start = time.perf_counter()
        sc = model_scores(est, theta_test, x_test, SUCCESS_THRESHOLD)
        t_pred = time.perf_counter() - start
        add(
            n_train=n_train,
            kind="model",
            method=method,
            learner=learner_name,
            rmse=sc.rmse,
            success_rate=sc.success_rate,
            fit_time=t_fit,
            predict_time=t_pred,
        )
        return est

    def add_scores(est, *, n_train, method, learner, fit_time=np.nan):
        """Score a fitted target model on the test set and add its row."""
        sc = model_scores(est, theta_test, x_test, SUCCESS_THRESHOLD)
        add(
            n_train=n_train,
            kind="model",
            method=method,
            learner=learner,
            rmse=sc.rmse,
            success_rate=sc.success_rate,
            fit_time=fit_time,
        )

    if config.truth:
        Zs_truth, Zt_truth = paired_samples(source, target, config.n_truth, random_state=rng)
        del Zs_truth
        Zt_truth = _noisy(Zt_truth, nj, config.noise, rng)
        for learner in config.learners:
            n = config.gp_max_rows * 2 if learner == "gp" else config.n_truth
            n = min(n, Zt_truth.shape[0])
            fit_model(learner, Zt_truth[:n, :nj], Zt_truth[:n, nj:], "truth", n)
            rows[-1]["kind"] = "truth"

    for n_train in config.n_train:
        Zs, Zt = paired_samples(source, target, n_train, random_state=rng)
        Zs = _noisy(Zs, nj, config.noise, rng)
        Zt = _noisy(Zt, nj, config.noise, rng)
        fitted = {}
        for name in config.mappings:
            if name in ("gp", "krr", "gmr", "mlp") and n_train > config.gp_mapping_max_n:
                continue
            est = _mapping(name, width, nj, config, lpa_options, seed)
            est, t_fit = _timed_fit(est, Zs, Zt)
            Z_hat, t_pred = _timed_predict(est, Zs_pool)
            sc = mapping_scores(Z_hat, Zt_pool, nj)
            fitted[name] = (est, Z_hat)
            k = getattr(est, "n_clusters_", None)
            add(
                n_train=n_train,
                kind="mapping",
                method=name,
                learner="",
                rmse=sc.rmse_x,
                success_rate=sc.success_rate,
                fit_time=t_fit,
                predict_time=t_pred,
                n_clusters=None if k is None else int(k),
            )
        for learner in config.learners:
            if learner == "gp" and n_train > config.gp_max_rows:
                continue  # cubic cost: the GP learner is measured up to gp_max_rows
            if "none" in config.methods:
                fit_model(learner, Zt[:, :nj], Zt[:, nj:], "none", n_train)
            for name in ("pa", "lpa"):
                if name not in config.methods or name not in fitted:
                    continue
                Z_hat = fitted[name][1]
                if learner == "gp" and Z_hat.shape[0] + n_train > config.gp_max_rows:
                    keep = max(config.gp_max_rows - n_train, 0)
                    Z_hat = Z_hat[rng.permutation(Z_hat.shape[0])[:keep]]
                Z_model = np.vstack([Z_hat, Zt])
                fit_model(learner, Z_model[:, :nj], Z_model[:, nj:], name, n_train)
                if (
                    name == "lpa"
                    and "lpa+res" in config.methods
                    and Z_hat.shape[0] > 0
                    and n_train <= config.gp_max_rows
                ):
                    # The prior must not have seen the target points, or its
                    # residuals there are ~0 and the residual GP learns nothing.
                    prior = make_learner(
                        learner, n_features=nj, random_state=seed, gp_restarts=config.gp_restarts
                    )
                    prior.fit(Z_hat[:, :nj], Z_hat[:, nj:])
                    res = ResidualRegressor(
                        prior, make_gp(nj, n_restarts=config.gp_restarts, random_state=seed)
                    )
                    res, t_fit = _timed_fit(res, Zt[:, :nj], Zt[:, nj:])
                    add_scores(
                        res, n_train=n_train, method="lpa+res", learner=learner, fit_time=t_fit
                    )
            if "feature" in config.methods:
                est = FeatureTransferRegressor(
                    source_fk,
                    make_learner(
                        learner, n_features=width, random_state=seed, gp_restarts=config.gp_restarts
                    ),
                )
                # The source model is exact here; a real source learns it from plenty of data.
                theta_in = Zt[:, :nj]
                est, t_fit = _timed_fit(est, theta_in, Zt[:, nj:])
                add_scores(est, n_train=n_train, method="feature", learner=learner, fit_time=t_fit)
        if "lpa" in fitted:
            direct = _DirectTransfer(fitted["lpa"][0], source_fk, nj)
            if "lpa_direct" in config.methods:
                add_scores(direct, n_train=n_train, method="lpa_direct", learner="")
            if "lpa_direct+res" in config.methods and n_train <= config.gp_max_rows:
                res = ResidualRegressor(
                    direct, make_gp(nj, n_restarts=config.gp_restarts, random_state=seed)
                )
                res, t_fit = _timed_fit(res, Zt[:, :nj], Zt[:, nj:])
                add_scores(
                    res, n_train=n_train, method="lpa_direct+res", learner="gp", fit_time=t_fit
                )
    return rows
