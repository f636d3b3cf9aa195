"""scikit-learn's own estimator checks (``parametrize_with_checks``) on every drape estimator.

The instances are small (few atoms, few iterations) so that the whole suite takes seconds. The
checks that cannot apply are declared by the estimators themselves
(``drape.estimators.expected_failed_checks``, each with its reason) and run as strict xfails:
an expected failure that starts passing fails the suite, so the list stays honest.
"""

import pickle

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.utils.estimator_checks import (
    check_estimator_cloneable,
    check_estimator_repr,
    check_get_params_invariance,
    check_no_attributes_set_in_init,
    check_set_params,
    parametrize_with_checks,
)

import drape
from drape.estimators import expected_failed_checks

_rng = np.random.default_rng(0)
# Three features: the width of most of the checks' data (scikit-learn's own SparseCoder
# instance in its check suite has the same shape).
_D = _rng.standard_normal((5, 3))
_D /= np.linalg.norm(_D, axis=1, keepdims=True)

ESTIMATORS = [
    drape.LinearSVC(max_iter=200),
    drape.SVC(),
    drape.SVC(probability=True),
    drape.SparseCoder(_D, alpha=0.1),
    drape.DictionaryLearner(n_components=3, batch_size=8, alpha=0.1, max_iter=200),
    drape.TwoLayerClassifier(),
]


@parametrize_with_checks(ESTIMATORS, expected_failed_checks=expected_failed_checks, xfail_strict=True)
def test_sklearn_compatible_estimator(estimator, check):
    check(estimator)


def test_every_expected_failure_has_a_reason():
    for est in ESTIMATORS:
        for check, reason in expected_failed_checks(est).items():
            assert check.startswith("check_") and len(reason) > 20, (type(est).__name__, check)


@pytest.mark.parametrize("check", [check_estimator_cloneable, check_estimator_repr, check_get_params_invariance,
                                   check_set_params, check_no_attributes_set_in_init])
def test_spatial_pyramid_pooling_api_checks(check):
    """Its samples are (codes, positions) pairs, so only the API checks apply (its tags say
    ``two_d_array = False``); the transform itself is tested against numpy in test_estimators."""
    check("SpatialPyramidPooling", drape.SpatialPyramidPooling())


def test_spatial_pyramid_pooling_tags_and_pickle():
    spp = drape.SpatialPyramidPooling(levels=(1, 2))
    assert spp.__sklearn_tags__().input_tags.two_d_array is False
    codes = _rng.standard_normal((7, 3)).astype(np.float32)
    pos = _rng.random((7, 2)).astype(np.float32)
    out = spp.fit_transform([(codes, pos)])
    back = pickle.loads(pickle.dumps(spp))
    np.testing.assert_array_equal(back.transform([(codes, pos)]), out)
    assert clone(spp).get_params() == spp.get_params()
