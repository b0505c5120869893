"""Write the legacy model files of ``tests/data/`` and the predictions they give.

Run once, with the code of main *before* the layered refactor of issue 11
(commit 484d5fc), from the repository root::

    .venv/bin/python tests/data/make_legacy_models.py

It saves one small model of every class and kind (``legacy_<name>.npz``, a few
KiB each) and ``legacy_predictions.npz``: the query rows and what each saved
model predicted for them (and, for the mixtures, their log-likelihoods), so
that ``tests/test_legacy_models.py`` can check that today's code loads those
files and predicts the same numbers. The files are committed: do not rerun this
script with newer code unless the model format changes on purpose.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from local_procrustes import LWPR, LocalProcrustes, Procrustes

HERE = Path(__file__).resolve().parent


def two_link(q: np.ndarray, l1: float, l2: float) -> np.ndarray:
    """Rows ``[q1, q2, x, y]`` of a planar 2-link arm (the paper's Sec. IV-A setup)."""
    return np.column_stack(
        [
            q,
            l1 * np.cos(q[:, 0]) + l2 * np.cos(q.sum(axis=1)),
            l1 * np.sin(q[:, 0]) + l2 * np.sin(q.sum(axis=1)),
        ]
    )


def joints(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform([0.0, 0.0], [np.pi / 2, np.pi], size=(n, 2))


def build() -> tuple[dict[str, object], dict[str, np.ndarray]]:
    q = joints(160, seed=0)
    Xs, Xt = two_link(q, 0.3, 0.25), two_link(q, 0.6, 0.2)
    # A target of another width (a 5th column) for the shared-space models.
    Xt_wide = np.column_stack([Xt, np.sin(q[:, 0] - q[:, 1])])
    q_more = joints(60, seed=2)
    Xs_more, Xt_more = two_link(q_more, 0.3, 0.25), two_link(q_more, 0.6, 0.2)

    models: dict[str, object] = {
        "procrustes": Procrustes().fit(Xs, Xt),
        "procrustes_shared": Procrustes(shared_dim=3).fit(Xs, Xt_wide),
        "lpa_latent": LocalProcrustes(latent_dim=3, n_min=8, c_min=1e-3, random_state=0).fit(
            Xs, Xt
        ),
        "lpa_plain_1d": LocalProcrustes(n_min=10, n_components_predict=2, random_state=1).fit(
            Xs, Xt[:, 2]
        ),
        "lpa_shrunk": LocalProcrustes(latent_dim=2, n_min=8, shrinkage=5.0, random_state=2).fit(
            Xs, Xt
        ),
        "lpa_shared_global": LocalProcrustes(shared_dim=3, n_min=8, random_state=3).fit(
            Xs, Xt_wide
        ),
        "lpa_shared_local": LocalProcrustes(
            shared_dim=3, latent_dim=2, projection="local", n_min=8, random_state=4
        ).fit(Xs, Xt_wide),
    }
    incremental = LocalProcrustes(latent_dim=3, n_min=8, random_state=5)
    incremental.partial_fit(Xs, Xt)
    for start in range(0, Xs_more.shape[0], 20):
        incremental.partial_fit(Xs_more[start : start + 20], Xt_more[start : start + 20])
    models["lpa_partial_fit"] = incremental
    models["lwpr"] = LWPR(n_epochs=3, init_D=25.0, random_state=0).fit(q, Xt[:, 2:])

    queries = {
        "query_source": two_link(joints(50, seed=1), 0.3, 0.25),
        "query_joints": joints(50, seed=1),
        # The next batch a loaded incremental model is updated with.
        "next_source": two_link(joints(20, seed=3), 0.3, 0.25),
        "next_target": two_link(joints(20, seed=3), 0.6, 0.2),
    }
    return models, queries


def expected(models: dict[str, object], queries: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """What every model gives on the queries (the numbers the test compares)."""
    out = dict(queries)
    for name, model in models.items():
        X = queries["query_joints"] if name == "lwpr" else queries["query_source"]
        out[f"{name}.predict"] = model.predict(X)
        if isinstance(model, LocalProcrustes):
            out[f"{name}.score_samples"] = model.score_samples(X)
            out[f"{name}.responsibilities"] = model.responsibilities(X)
    return out


def main() -> None:
    models, queries = build()
    for name, model in models.items():
        model.save(HERE / f"legacy_{name}.npz")
    # Predictions of the incremental model after one more batch (partial_fit
    # continues from the saved statistics).
    out = expected(models, queries)
    again = models["lpa_partial_fit"]
    again.partial_fit(queries["next_source"], queries["next_target"])
    out["lpa_partial_fit.after_update.predict"] = again.predict(queries["query_source"])
    np.savez_compressed(HERE / "legacy_predictions.npz", **out)
    for path in sorted(HERE.glob("legacy_*.npz")):
        print(f"{path.name}: {path.stat().st_size / 1024:.1f} KiB")


if __name__ == "__main__":
    main()
