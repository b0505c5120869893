"""scikit-learn's estimator contract for both mapping estimators."""

from sklearn.utils.estimator_checks import parametrize_with_checks

from local_procrustes import LocalProcrustes, Procrustes
from local_procrustes.mappings import AutoMapping, LocalGPMapping

# fit(X_source, X_target) names the two row-paired arrays by their role, as the
# paper does; the check insists on the literal names (X, y). Positional calls,
# which every scikit-learn tool makes, behave exactly as fit(X, y).
_NAMED_PAIRS = "fit takes (X_source, X_target), the paper's paired arrays, not (X, y)"
EXPECTED_FAILED = {"check_fit_score_takes_y": _NAMED_PAIRS}


@parametrize_with_checks(
    [
        Procrustes(),
        LocalProcrustes(random_state=0),
        LocalGPMapping(random_state=0),
        # Every candidate kind (PA, LPA, a GP), three folds: the contract does not depend
        # on how many candidates compete, and the six defaults triple the checks' time.
        AutoMapping(candidates=("pa", "lpa", "gp_identity"), random_state=0),
    ],
    expected_failed_checks=lambda est: EXPECTED_FAILED,
)
def test_sklearn_contract(estimator, check):
    check(estimator)
