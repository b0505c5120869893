import numpy as np
import pytest

from local_procrustes import experiments
from local_procrustes.experiments import twolink
from local_procrustes.report import rows_to_csv
from local_procrustes.runner import cache_key, run_experiment, run_seeds

CONFIG = twolink.SCALES["tiny"]


def test_seeds_come_from_one_base_seed():
    seeds = run_seeds(7, 5)
    assert seeds == run_seeds(7, 5)
    assert seeds[:3] == run_seeds(7, 3)  # adding runs keeps the first ones
    assert len(set(seeds)) == 5
    assert run_seeds(8, 5) != seeds


def test_cache_key_depends_on_config_and_seed():
    key = cache_key("twolink", CONFIG, 1)
    assert key == cache_key("twolink", CONFIG, 1)
    assert key != cache_key("twolink", CONFIG, 2)
    assert key != cache_key(
        "twolink", experiments.config_for("twolink", "tiny", {"n_test": 301}), 1
    )
    assert key != cache_key("linksweep", CONFIG, 1)


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    return run_experiment("twolink", CONFIG, base_seed=3, progress=False)


def test_rows_are_tagged_and_in_run_order(serial):
    runs = [row["run"] for row in serial.rows]
    assert runs == sorted(runs) and set(runs) == {0, 1}
    seeds = run_seeds(3, 2)
    assert all(row["seed"] == seeds[row["run"]] for row in serial.rows)
    assert all(row["experiment"] == "twolink" for row in serial.rows)
    assert serial.artefacts is not None and "err_lpa" in serial.artefacts


def test_same_numbers_with_two_jobs(serial):
    parallel = run_experiment("twolink", CONFIG, base_seed=3, jobs=2, progress=False)
    assert rows_to_csv(parallel.rows) == rows_to_csv(serial.rows)
    for key, value in serial.artefacts.items():
        np.testing.assert_array_equal(parallel.artefacts[key], value)


def test_same_numbers_on_a_dask_cluster(serial):
    import distributed  # extra 'dask', which make always installs: never a quiet skip

    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        on_dask = run_experiment(
            "twolink", CONFIG, base_seed=3, dask_address=client, progress=False
        )
        by_address = run_experiment(
            "twolink", CONFIG, base_seed=3, dask_address=cluster.scheduler_address, progress=False
        )
    assert rows_to_csv(on_dask.rows) == rows_to_csv(serial.rows)
    assert rows_to_csv(by_address.rows) == rows_to_csv(serial.rows)


def test_interrupted_run_resumes_without_recomputing(tmp_path, monkeypatch, serial):
    config = experiments.config_for("twolink", "tiny", {"n_runs": 4, "sizes": [25]})
    reference = run_experiment("twolink", config, base_seed=3, progress=False)
    calls = []
    real_run = twolink.run

    def interrupted(cfg, seed):
        if len(calls) == 2:
            raise KeyboardInterrupt  # killed while the third run was going
        calls.append(seed)
        return real_run(cfg, seed)

    monkeypatch.setattr(twolink, "run", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_experiment("twolink", config, base_seed=3, cache_dir=tmp_path, progress=False)
    assert len(list(tmp_path.glob("run-*.json"))) == 2
    assert not list(tmp_path.glob(".*.tmp"))  # nothing half-written

    calls.clear()
    monkeypatch.setattr(twolink, "run", lambda cfg, seed: calls.append(seed) or real_run(cfg, seed))
    resumed = run_experiment("twolink", config, base_seed=3, cache_dir=tmp_path, progress=False)
    assert len(calls) == 2  # only the two missing runs
    assert resumed.n_cached == 3  # two runs and the artefacts
    assert rows_to_csv(resumed.rows) == rows_to_csv(reference.rows)

    calls.clear()
    again = run_experiment("twolink", config, base_seed=3, cache_dir=tmp_path, progress=False)
    assert calls == [] and again.n_computed == 0
    fresh = run_experiment(
        "twolink", config, base_seed=3, cache_dir=tmp_path, fresh=True, progress=False
    )
    assert len(calls) == 4 and fresh.n_cached == 0
    assert rows_to_csv(fresh.rows) == rows_to_csv(reference.rows)


def test_corrupt_cache_entry_is_recomputed(tmp_path):
    config = experiments.config_for("twolink", "tiny", {"n_runs": 1, "sizes": [25]})
    first = run_experiment("twolink", config, cache_dir=tmp_path, progress=False)
    (entry,) = tmp_path.glob("run-*.json")
    entry.write_text("{not json")
    second = run_experiment("twolink", config, cache_dir=tmp_path, progress=False)
    assert second.n_computed == 1
    assert rows_to_csv(second.rows) == rows_to_csv(first.rows)


def test_bad_arguments():
    with pytest.raises(ValueError, match="unknown experiment"):
        run_experiment("nope", CONFIG)
    with pytest.raises(ValueError, match="jobs"):
        run_experiment("twolink", CONFIG, jobs=0)
    with pytest.raises(ValueError, match="unknown setting"):
        experiments.config_for("twolink", "tiny", {"n_rums": 3})


def test_costliest_runs_start_first():
    # Longest-processing-time order: every experiment states a run's cost, artefacts go
    # first, and within one experiment the runs keep their order.
    from local_procrustes.runner import Task, _longest_first

    for name in experiments.names():
        assert experiments.get(name).RUN_COST > 0, name
    tasks = [
        Task("twolink", "artefacts", 0, 1, "a"),
        Task("twolink", "run", 0, 1, "b"),
        Task("twolink", "run", 1, 2, "c"),
        Task("dynamics", "run", 0, 3, "d"),
        Task("dynamics", "run", 1, 4, "e"),
        Task("threedof", "run", 0, 5, "f"),
    ]
    assert [t.key for t in _longest_first(tasks)] == ["a", "d", "e", "f", "b", "c"]
