"""The scikit-learn contract of drape's estimators, and each against its scikit-learn
counterpart on small data."""

import pickle

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.datasets import make_classification
from sklearn.decomposition import MiniBatchDictionaryLearning
from sklearn.decomposition import SparseCoder as SkSparseCoder
from sklearn.model_selection import GridSearchCV, cross_val_score
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC as SkSVC
from sklearn.svm import LinearSVC as SkLinearSVC

import drape


@pytest.fixture(scope="module")
def data():
    X, y = make_classification(n_samples=240, n_features=12, n_informative=6, n_classes=3,
                               n_clusters_per_class=1, class_sep=1.2, random_state=0)
    names = np.array(["jeans", "shorts", "sweater"])[y]  # string labels, as users have
    return X.astype(np.float32), names


def _primal(est_w, b, X, y_pm, C, squared):
    """½‖[w; b]‖² + C Σ loss (LIBLINEAR's objective, bias regularised)."""
    margin = 1 - y_pm * (X.astype(np.float64) @ est_w + b)
    loss = np.maximum(margin, 0)
    return 0.5 * (est_w @ est_w + b * b) + C * (loss**2 if squared else loss).sum()


@pytest.mark.parametrize("loss", ["hinge", "squared_hinge"])
def test_linear_svc_matches_liblinear(data, loss):
    X, y = data
    ours = drape.LinearSVC(C=0.5, loss=loss, tol=1e-4, max_iter=5000).fit(X, y)
    sk = SkLinearSVC(C=0.5, loss=loss, tol=1e-4, max_iter=50000, dual=True, random_state=0).fit(X.astype(np.float64), y)
    assert list(ours.classes_) == list(sk.classes_)
    assert ours.coef_.shape == sk.coef_.shape and ours.n_features_in_ == 12
    # Same (strictly convex) problem per one-vs-rest machine: primal objectives agree.
    for c in range(3):
        ypm = np.where(y == ours.classes_[c], 1.0, -1.0)
        p_ours = _primal(ours.coef_[c], ours.intercept_[c], X, ypm, 0.5, loss == "squared_hinge")
        p_sk = _primal(sk.coef_[c], sk.intercept_[c], X, ypm, 0.5, loss == "squared_hinge")
        assert abs(p_ours - p_sk) <= 1e-3 * p_sk
    np.testing.assert_allclose(ours.coef_, sk.coef_, atol=2e-2)
    agree = (ours.predict(X) == sk.predict(X)).mean()
    assert agree >= 0.99
    assert abs(ours.score(X, y) - sk.score(X, y)) <= 0.01


def test_svc_matches_libsvm(data):
    X, y = data
    ours = drape.SVC(C=2.0, gamma=0.1).fit(X, y)
    sk = SkSVC(C=2.0, gamma=0.1, kernel="rbf", decision_function_shape="ovo").fit(X.astype(np.float64), y)
    dec_ours = drape.SVC(C=2.0, gamma=0.1, decision_function_shape="ovo").fit(X, y).decision_function(X)
    np.testing.assert_allclose(dec_ours, sk.decision_function(X), atol=5e-3)
    assert (ours.predict(X) == sk.predict(X)).mean() >= 0.99
    assert abs(ours.n_support_total_ - sk.support_.size) <= 3
    # "ovr" is scikit-learn's transform of the pairwise values.
    sk_ovr = SkSVC(C=2.0, gamma=0.1).fit(X.astype(np.float64), y)
    np.testing.assert_allclose(ours.decision_function(X), sk_ovr.decision_function(X), atol=5e-3)
    # Binary: > 0 favours classes_[1], as in scikit-learn.
    m = y != "sweater"
    b = drape.SVC(C=2.0, gamma=0.1).fit(X[m], y[m])
    sb = SkSVC(C=2.0, gamma=0.1).fit(X[m].astype(np.float64), y[m])
    np.testing.assert_allclose(b.decision_function(X[m]), sb.decision_function(X[m]), atol=5e-3)


def test_svc_probabilities(data):
    X, y = data
    p = drape.SVC(C=2.0, gamma=0.1, probability=True).fit(X, y).predict_proba(X)
    assert p.shape == (len(X), 3)
    np.testing.assert_allclose(p.sum(1), 1.0, atol=1e-6)
    assert (np.array(["jeans", "shorts", "sweater"])[p.argmax(1)] == y).mean() > 0.9
    plain = drape.SVC().fit(X, y)
    assert not hasattr(plain, "predict_proba")
    with pytest.raises(AttributeError, match="predict_proba"):
        plain.predict_proba(X)


def _lasso_objective(D, X, W, alpha):
    r = X.astype(np.float64) - W.astype(np.float64) @ D.astype(np.float64)
    return 0.5 * (r**2).sum(1) + alpha * np.abs(W).sum(1)


def test_sparse_coder_matches_sklearn_objective():
    rng = np.random.default_rng(1)
    D = rng.standard_normal((24, 16)).astype(np.float32)
    D /= np.linalg.norm(D, axis=1, keepdims=True)
    X = rng.standard_normal((50, 16)).astype(np.float32)
    ours = drape.SparseCoder(D, alpha=0.2).fit_transform(X)
    sk = SkSparseCoder(D.astype(np.float64), transform_algorithm="lasso_cd", transform_alpha=0.2,
                       transform_max_iter=10000).transform(X.astype(np.float64))
    po, ps = _lasso_objective(D, X, ours, 0.2), _lasso_objective(D, X, sk, 0.2)
    assert (po <= ps * (1 + 1e-4) + 1e-6).all()  # exact solver: never worse than coordinate descent
    np.testing.assert_allclose(po, ps, rtol=1e-3)
    np.testing.assert_allclose(ours, sk, atol=5e-3)
    pos = drape.SparseCoder(D, alpha=0.2, positive=True).fit_transform(X)
    assert (pos >= 0).all()


def test_dictionary_learner_reaches_sklearn_objective():
    rng = np.random.default_rng(2)
    atoms = rng.standard_normal((12, 20))
    atoms /= np.linalg.norm(atoms, axis=1, keepdims=True)
    W = rng.standard_normal((1500, 12)) * (rng.random((1500, 12)) < 0.2)
    X = (W @ atoms + 0.01 * rng.standard_normal((1500, 20))).astype(np.float32)
    train, test = X[:1200], X[1200:]
    ours = drape.DictionaryLearner(n_components=12, alpha=0.1, batch_size=64, n_passes=5, random_state=0).fit(train)
    sk = MiniBatchDictionaryLearning(n_components=12, alpha=0.1, batch_size=64, max_iter=5, random_state=0).fit(train)
    assert ours.components_.shape == (12, 20)
    np.testing.assert_allclose(np.linalg.norm(ours.components_, axis=1), 1.0, rtol=1e-4)
    sk_codes = SkSparseCoder(sk.components_, transform_algorithm="lasso_cd", transform_alpha=0.1).transform(test)
    o = _lasso_objective(ours.components_, test, ours.transform(test), 0.1).mean()
    s = _lasso_objective(sk.components_, test, sk_codes, 0.1).mean()
    assert o <= 1.1 * s, (o, s)
    # partial_fit continues learning and returns self.
    steps = ours.n_steps_
    assert ours.partial_fit(train[:64]) is ours and ours.n_steps_ == steps + 1


def test_spatial_pyramid_pooling_against_numpy():
    rng = np.random.default_rng(3)
    k = 5
    images = []
    for n in (30, 12):
        codes = rng.standard_normal((n, k)).astype(np.float32) * (rng.random((n, k)) < 0.4)
        pos = rng.random((n, 2)).astype(np.float32)
        images.append((codes, pos))
    out = drape.SpatialPyramidPooling().fit_transform(images)
    assert out.shape == (2, 21 * k)
    for (codes, pos), row in zip(images, out):
        expect = []
        for L in (1, 2, 4):
            cell = np.minimum((pos * L).astype(int), L - 1)
            for cy in range(L):
                for cx in range(L):
                    sel = (cell[:, 0] == cx) & (cell[:, 1] == cy)
                    expect.append(np.abs(codes[sel]).max(0) if sel.any() else np.zeros(k))
        e = np.concatenate(expect)
        np.testing.assert_allclose(row, e / np.linalg.norm(e), rtol=1e-6, atol=1e-7)
    import scipy.sparse as sp

    sparse_out = drape.SpatialPyramidPooling().fit_transform([(sp.csr_matrix(c), p) for c, p in images])
    np.testing.assert_array_equal(sparse_out, out)


@pytest.mark.parametrize("make", [
    lambda: drape.LinearSVC(C=0.5),
    lambda: drape.SVC(C=2.0, gamma=0.1),
])
def test_classifier_contract(data, make):
    X, y = data
    est = make()
    assert est.fit(X, y) is est
    params = est.get_params()
    c = clone(est)
    assert c.get_params() == params and not hasattr(c, "classes_")
    restored = pickle.loads(pickle.dumps(est))
    np.testing.assert_array_equal(restored.predict(X), est.predict(X))
    np.testing.assert_array_equal(restored.decision_function(X), est.decision_function(X))
    with pytest.raises(ValueError, match="features"):
        est.predict(X[:, :5])
    pipe = Pipeline([("scale", StandardScaler()), ("clf", make())])
    scores = cross_val_score(pipe, X, y, cv=3)
    assert scores.mean() > 0.8
    grid = GridSearchCV(make(), {"C": [0.1, 1.0]}, cv=3).fit(X, y)
    assert grid.best_params_["C"] in (0.1, 1.0) and grid.best_score_ > 0.8


def test_transformer_contract():
    rng = np.random.default_rng(4)
    X = rng.standard_normal((300, 10)).astype(np.float32)
    dl = drape.DictionaryLearner(n_components=8, alpha=0.2, batch_size=32, random_state=0)
    Xt = dl.fit(X).transform(X)
    r = pickle.loads(pickle.dumps(dl))
    np.testing.assert_array_equal(r.transform(X), Xt)
    assert clone(dl).get_params() == dl.get_params()
    coder = drape.SparseCoder(dl.components_, alpha=0.2)
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(coder.fit(X))).transform(X), coder.transform(X))
    y = (X[:, 0] > 0).astype(int)
    pipe = Pipeline([("code", drape.SparseCoder(dl.components_, alpha=0.05)), ("svm", drape.LinearSVC())])
    assert cross_val_score(pipe, X, y, cv=3).mean() > 0.7


def _grasps(Y, size=6, seed=5):
    """Groups of `size` images of one (category, label): the grasps the two-layer classifier
    votes over (a grasp holds the garment at one grasp point)."""
    rng = np.random.default_rng(seed)
    groups = np.empty(len(Y), dtype=np.int64)
    g = 0
    keys = np.array([f"{c}/{lab}" for c, lab in Y])
    for c in np.unique(keys):
        idx = rng.permutation(np.flatnonzero(keys == c))
        for k in range(0, len(idx), size):
            groups[idx[k:k + size]] = g
            g += 1
    return groups


@pytest.fixture(scope="module")
def two_layer_data(data):
    X, y = data
    # Grasp point labels: within each category, the label is the sign pattern of feature 0.
    labels = np.where(X[:, 0] > np.median(X[:, 0]), 2, 1)
    Y = np.stack([y, labels], axis=1)
    geometry = {c: np.array([[0.0, 0.0, 0.0], [0.3, 0.0, 0.0]]) for c in np.unique(y)}
    return X, y, Y, geometry, _grasps(Y)


def test_two_layer_classifier(two_layer_data):
    X, y, Y, geometry, groups = two_layer_data
    est = drape.TwoLayerClassifier(geometry=geometry, C1=2.0, gamma=0.1, C2=1.0, random_state=0)
    assert est.fit(X, Y) is est
    assert list(est.classes_) == ["jeans", "shorts", "sweater"] and est.n_outputs_ == 2
    group = X[y == "shorts"][:9]
    d = est.predict_group(group)
    assert isinstance(d, drape.estimators.GroupDecision)
    assert d.category == "shorts" and d.vote_share >= 0.6 and d.label in (1, 2)
    assert list(d.image_categories).count("shorts") >= 6 and len(d.image_labels) == 9
    r = pickle.loads(pickle.dumps(est))
    rd = r.predict_group(group)
    assert (rd.category, rd.label, rd.vote_share) == (d.category, d.label, d.vote_share)
    cp = clone(est).get_params()
    assert cp.pop("geometry").keys() == geometry.keys()
    assert cp == {k: v for k, v in est.get_params().items() if k != "geometry"}
    # Per image, its grasp's answer: one row per image, every image of a grasp alike.
    pred = est.predict(X, groups=groups)
    assert pred.shape == (len(X), 2)
    for g in np.unique(groups)[:10]:
        rows = pred[groups == g]
        assert all(tuple(r) == tuple(rows[0]) for r in rows)
    # Voting over a grasp fixes some of the single images' mistakes.
    assert est.score(X, Y, groups=groups) >= est.score(X, Y) - 0.02
    ids, decisions = est.predict_groups(X, groups)
    assert len(ids) == len(decisions) == len(np.unique(groups))
    # A group whose images split between categories is undecided (regrasp): None.
    mixed = np.concatenate([X[y == "jeans"][:3], X[y == "shorts"][:3], X[y == "sweater"][:3]])
    assert est.predict_group(mixed).category is None
    undecided = est.predict(mixed, groups=np.zeros(9, int))
    assert undecided.dtype == object and undecided[0, 0] is None and undecided[0, 1] is None
    with pytest.raises(ValueError, match="geometry lacks"):
        drape.TwoLayerClassifier(geometry={"jeans": geometry["jeans"]}).fit(X, Y)
    with pytest.raises(ValueError, match="geometry must map"):
        drape.TwoLayerClassifier().fit(X, Y)
    with pytest.raises(ValueError, match="groups must be 1-D"):
        est.predict(X, groups=groups[:5])
    # Categories only: layer 1 and the vote.
    cats = drape.TwoLayerClassifier(C1=2.0, gamma=0.1).fit(X, y)
    assert cats.n_outputs_ == 1 and cats.predict(X).shape == (len(X),)
    assert cats.score(X, y, groups=groups) > 0.9


def test_two_layer_in_pipeline_grid_search_and_cross_validation(two_layer_data):
    from sklearn.model_selection import GroupKFold

    X, y, Y, geometry, groups = two_layer_data
    pipe = Pipeline([("scale", StandardScaler()), ("clf", drape.TwoLayerClassifier(geometry=geometry, gamma=0.1))])
    cv = GroupKFold(n_splits=3)
    scores = cross_val_score(pipe, X, Y, groups=groups, cv=cv)
    assert scores.shape == (3,) and scores.mean() > 0.6
    grid = GridSearchCV(pipe, {"clf__C1": [0.5, 2.0], "clf__vote_threshold": [0.5, 0.8]}, cv=cv)
    grid.fit(X, Y, groups=groups)
    assert grid.best_params_["clf__C1"] in (0.5, 2.0) and grid.best_score_ > 0.6
    # With metadata routing, the same groups reach fit and score: whole grasps are scored.
    import sklearn

    with sklearn.config_context(enable_metadata_routing=True):
        clf = drape.TwoLayerClassifier(geometry=geometry, gamma=0.1).set_fit_request(groups=True)
        clf = clf.set_score_request(groups=True)
        routed = cross_val_score(clf, X, Y, cv=cv, params={"groups": groups})
        assert routed.shape == (3,) and routed.mean() > 0.6


def test_random_state_none_draws_a_seed_and_an_int_is_the_seed(data):
    X, y = data
    from drape.estimators import _seed

    assert _seed(7) == 7
    draws = {_seed(None) for _ in range(5)}
    assert len(draws) > 1  # a fresh seed each time, not 0
    rs = np.random.RandomState(3)
    assert _seed(np.random.RandomState(3)) == _seed(rs)
    with pytest.raises(ValueError, match="random_state"):
        _seed(-1)
    a = drape.LinearSVC(random_state=4).fit(X, y).coef_
    b = drape.LinearSVC(random_state=4).fit(X, y).coef_
    np.testing.assert_array_equal(a, b)


def test_sparse_coder_is_stateless_and_transform_does_not_fit():
    rng = np.random.default_rng(6)
    D = rng.standard_normal((5, 4)).astype(np.float32)
    D /= np.linalg.norm(D, axis=1, keepdims=True)
    coder = drape.SparseCoder(D)
    X = rng.standard_normal((3, 4))
    codes = coder.transform(X)
    assert codes.shape == (3, 5) and codes.dtype == np.float32
    assert not [k for k in vars(coder) if k.endswith("_")]  # no learned attribute appeared
    assert coder.n_components_ == 5 and coder.n_features_in_ == 4
    with pytest.raises(ValueError, match="features"):
        coder.transform(rng.standard_normal((3, 6)))
