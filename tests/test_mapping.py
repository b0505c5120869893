"""The mapping contract (``_mapping.py``): the base class, the registry, and no second registry."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from local_procrustes import LocalProcrustes, Procrustes
from local_procrustes._mapping import register_mapping
from local_procrustes.io import load
from local_procrustes.mappings import (
    AutoMapping,
    LocalGPMapping,
    MappingEstimator,
    make_mapping,
    mapping_names,
    mapping_summary,
)

SRC = Path(__file__).resolve().parents[1] / "src" / "local_procrustes"
# The modules that may name mapping classes next to mapping names: the mappings themselves.
MAPPING_MODULES = ("_mapping.py", "procrustes.py", "local/", "mappings/")
_FACTORY_VALUES = (ast.Lambda, ast.Name, ast.Attribute, ast.Call)
MAPPING_CLASSES = {"Procrustes", "LocalProcrustes", "LocalGPMapping", "AutoMapping", "ChainMapping"}


def _pairs(n=60, seed=0):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-1, 1, size=(n, 2))
    Xs = np.column_stack([q, np.cos(q).sum(1), np.sin(q).sum(1)])
    Xt = np.column_stack([q, 1.3 * np.cos(q).sum(1), np.sin(q).sum(1) + q[:, 0] ** 2])
    return Xs, Xt


def test_every_registered_name_builds_its_mapping():
    expected = {"pa", "lpa", "lpa_nmin4", "lpa_nmin10", "gp", "gp_identity", "gp_pa"}
    assert expected | {"gp_zero", "gp_lpa", "auto"} <= set(mapping_names())
    for name in mapping_names():
        est = make_mapping(name, width=4, random_state=3)
        assert isinstance(est, MappingEstimator), name
        assert mapping_summary(name)
    assert make_mapping("lpa_nmin4", width=4).n_min == 16
    assert make_mapping("gp_pa").base == "procrustes"
    assert make_mapping("lpa", random_state=7).random_state == 7
    assert make_mapping("lpa", random_state=7, n_min=30).n_min == 30  # params override


def test_registry_refuses_unknown_names_missing_width_and_a_second_table():
    with pytest.raises(ValueError, match=r"unknown mapping 'magic'; known: .*\bgp_identity\b"):
        make_mapping("magic")
    with pytest.raises(ValueError, match="needs the source width"):
        make_mapping("lpa_nmin4")
    with pytest.raises(ValueError, match="registered twice"):
        register_mapping("pa", "another PA")(lambda width, random_state: Procrustes())


@pytest.mark.parametrize("name", ["pa", "lpa", "gp", "auto"])
def test_base_fit_keeps_column_names_and_saves_them(tmp_path, name):
    Xs, Xt = _pairs()
    est = make_mapping(name, width=4, random_state=0)
    names_s, names_t = ["q1", "q2", "a", "b"], ["q1", "q2", "x", "y"]
    est.fit(Xs, Xt, source_columns=names_s, target_columns=names_t)
    assert est.source_columns_ == names_s and est.target_columns_ == names_t
    est.save(tmp_path / "m.npz")
    back = load(tmp_path / "m.npz")
    assert back.source_columns_ == names_s and back.target_columns_ == names_t
    np.testing.assert_array_equal(back.predict(Xs), est.predict(Xs))
    plain = make_mapping(name, width=4, random_state=0).fit(Xs, Xt)
    assert plain.source_columns_ is None
    described = est.describe()
    assert described["model"] == type(est).__name__ and described["source names"] == "q1, q2, a, b"


def test_base_fit_refuses_bad_column_names():
    Xs, Xt = _pairs()
    with pytest.raises(ValueError, match="source_columns names 3 columns; the rows have 4"):
        Procrustes().fit(Xs, Xt, source_columns=["a", "b", "c"], target_columns=list("abcd"))
    with pytest.raises(ValueError, match="both source_columns and target_columns"):
        Procrustes().fit(Xs, Xt, source_columns=list("abcd"))
    with pytest.raises(TypeError, match="not one string"):
        Procrustes().fit(Xs, Xt, source_columns="abcd", target_columns="abcd")


def test_too_few_pairs_are_refused_with_the_number_needed():
    Xs, Xt = _pairs(4)
    # An affine map from 4 columns has 5 unknowns a target column.
    for est in (Procrustes(), AutoMapping(), LocalGPMapping(base="procrustes")):
        with pytest.raises(ValueError, match=r"needs at least 5 pairs .* from 4 source"):
            est.fit(Xs, Xt)
    LocalGPMapping(base="identity").fit(Xs, Xt)  # a GP of the residual needs no more than 2
    Procrustes(shared_dim=2).fit(Xs[:3], Xt[:3])  # in a 2-D shared space: 3 pairs


def test_copied_columns_and_support_follow_the_contract():
    Xs, Xt = _pairs()
    gp = LocalGPMapping(random_state=0).fit(Xs, Xt)
    np.testing.assert_array_equal(gp.copy_from_, [0, 1, -1, -1])
    pred = gp.predict(Xs + 0.01)
    np.testing.assert_array_equal(pred[:, :2], Xs[:, :2] + 0.01)  # copied bit for bit
    assert gp.has_support and not Procrustes().fit(Xs, Xt).has_support
    assert LocalProcrustes(random_state=0).fit(Xs, Xt).has_support
    with pytest.raises(NotImplementedError, match="Procrustes has no support score"):
        Procrustes().fit(Xs, Xt).support(Xs)
    assert "copied exactly" in gp.describe() and gp.describe()["copied exactly"] == "c0, c1"


def test_auto_mapping_names_a_candidate_that_could_not_be_scored():
    Xs, Xt = _pairs(14)
    # Folds of 9-10 pairs: LPA with n_min = 40 cannot be fitted on them.
    with pytest.warns(RuntimeWarning, match=r"not scored on these pairs: lpa_nmin10 \("):
        auto = AutoMapping(candidates=("pa", "lpa_nmin10"), random_state=0).fit(Xs, Xt)
    assert auto.validation_rmse_["lpa_nmin10"] == np.inf and "lpa_nmin10" in auto.failures_
    assert auto.best_ == "pa"
    assert "not scored: lpa_nmin10" in auto.describe()


# -- no name -> mapping table outside the registry -----------------------------------------------
def _string_constants(node) -> list[str]:
    return [
        n.value for n in ast.walk(node) if isinstance(n, ast.Constant) and isinstance(n.value, str)
    ]


def name_tables(source: str, names: set[str]) -> list[int]:
    """Lines of dict literals mapping >= 2 mapping names to callables, and of functions that
    compare a value with >= 2 mapping names and build a mapping class themselves (a second
    factory). Tables of labels or styles (strings, dicts) are not factories."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Dict):
            keyed = {
                k.value
                for k, v in zip(node.keys, node.values, strict=True)
                if isinstance(k, ast.Constant) and isinstance(v, _FACTORY_VALUES)
            }
            if len(keyed & names) >= 2:
                found.append(node.lineno)
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            compared = set()
            for sub in ast.walk(node):
                if isinstance(sub, ast.Compare):
                    compared |= set(_string_constants(sub)) & names
            builds = any(
                isinstance(sub, ast.Call)
                and isinstance(sub.func, ast.Name)
                and sub.func.id in MAPPING_CLASSES
                for sub in ast.walk(node)
            )
            if len(compared) >= 2 and builds:
                found.append(node.lineno)
    return found


def test_no_name_to_mapping_table_outside_the_registry():
    names = set(mapping_names())
    offenders = {}
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC).as_posix()
        if rel.startswith(MAPPING_MODULES):
            continue
        lines = name_tables(path.read_text(), names)
        if lines:
            offenders[rel] = lines
    assert not offenders, f"name -> mapping tables outside the registry: {offenders}"


def test_the_table_finder_catches_planted_tables():
    names = {"pa", "lpa", "gp"}
    planted_dict = 'F = {"pa": lambda: Procrustes(), "lpa": make_lpa}\n'
    planted_chain = (
        "def make(name):\n"
        "    if name == 'pa':\n        return Procrustes()\n"
        "    if name == 'lpa':\n        return LocalProcrustes()\n"
    )
    registry_call = "def make(name):\n    return make_mapping(name)\n"
    labels = 'L = {"pa": "PA", "lpa": "LPA", "gp": {"color": "k"}}\n'
    assert name_tables(labels, names) == []
    assert name_tables(planted_dict, names) == [1]
    assert name_tables(planted_chain, names) == [1]
    assert name_tables(registry_call, names) == []
