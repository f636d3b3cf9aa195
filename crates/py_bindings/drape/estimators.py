"""scikit-learn estimators over drape's Rust stages (needs ``pip install drape[sklearn]``).

Each class follows the scikit-learn estimator contract and passes
``sklearn.utils.estimator_checks.parametrize_with_checks`` (the test suite runs it; the few
checks that cannot apply are declared with their reason in :data:`EXPECTED_FAILED_CHECKS`):
hyper-parameters are the keyword arguments of ``__init__`` stored unchanged, ``fit`` returns
``self``, learned attributes end in ``_``, input goes through scikit-learn's own validation
(so its error messages and ``NotFittedError`` are scikit-learn's), ``random_state`` follows
scikit-learn (``None`` = a fresh seed from numpy's global generator, an int = that seed, a
``RandomState`` = a seed drawn from it), and fitted estimators pickle (the Rust model travels as
JSON). The computation is float32, in Rust.

* :class:`SparseCoder` — Lasso codes over a fixed dictionary (scikit-learn ``SparseCoder``).
* :class:`DictionaryLearner` — online dictionary learning (``MiniBatchDictionaryLearning``).
* :class:`SpatialPyramidPooling` — per-image (codes, positions) → pooled pyramid vector.
* :class:`LinearSVC` — LIBLINEAR-style linear SVM (``sklearn.svm.LinearSVC``).
* :class:`SVC` — RBF-kernel SVM, one-vs-one (``sklearn.svm.SVC(kernel="rbf")``).
* :class:`TwoLayerClassifier` — the paper's two-layer category / grasp point classifier.
"""

from __future__ import annotations

import json
import numbers
from dataclasses import dataclass
from typing import Any, Mapping, Optional, Sequence, Union

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin, TransformerMixin
from sklearn.exceptions import NotFittedError
from sklearn.utils import check_random_state
from sklearn.utils.metaestimators import available_if
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, validate_data

from . import _drape
from ._arrays import as_array
from ._config import config_json_raw as config_json

__all__ = [
    "SparseCoder", "DictionaryLearner", "SpatialPyramidPooling", "LinearSVC", "SVC", "TwoLayerClassifier",
    "GroupDecision", "NotFittedError", "EXPECTED_FAILED_CHECKS",
]

RandomState = Union[int, np.random.RandomState, None]


def _seed(random_state: RandomState) -> int:
    """The Rust seed (u64) of a scikit-learn ``random_state``."""
    if isinstance(random_state, numbers.Integral) and not isinstance(random_state, bool):
        if random_state < 0:
            raise ValueError(f"random_state = {random_state} must be a non-negative integer, a RandomState or None")
        return int(random_state)
    return int(check_random_state(random_state).randint(np.iinfo(np.int32).max))


def _X(est: BaseEstimator, X: Any, reset: bool) -> np.ndarray:
    """X validated by scikit-learn (float32, C order, finite, dense, ≥ 1 sample and feature)."""
    return validate_data(est, X, reset=reset, dtype=np.float32, order="C")


def _classes(y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    check_classification_targets(y)
    classes, yi = np.unique(y, return_inverse=True)
    if len(classes) < 2:
        raise ValueError(
            "This classifier needs samples of at least 2 classes in the data, but the data contains only one "
            f"class: {classes[0]!r}"
        )
    return classes, yi.astype(np.uint32)


class _RustModel:
    """Pickling of the Rust model held in ``_model``: its JSON text travels instead."""

    _rust_type: Any = None

    def __getstate__(self) -> dict[str, Any]:
        state: dict[str, Any] = dict(getattr(super(), "__getstate__")())
        if "_model" in state:
            state["_model"] = state["_model"].to_json()
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        state = dict(state)
        if isinstance(state.get("_model"), str):
            state["_model"] = self._rust_type.from_json(state["_model"])
        getattr(super(), "__setstate__")(state)


def _codes_dense(indptr: np.ndarray, indices: np.ndarray, values: np.ndarray, n: int, k: int) -> np.ndarray:
    out = np.zeros((n, k), dtype=np.float32)
    rows = np.repeat(np.arange(n), np.diff(indptr))
    out[rows, indices] = values
    return out


_SOLVERS = {"active_set": "ActiveSet", "fista": "Fista", "ista": "Ista"}


def _lasso_json(alpha: float, solver: str, tol: float, max_iter: int, positive: bool) -> str:
    if solver not in _SOLVERS:
        raise ValueError(f"solver = {solver!r} must be one of {sorted(_SOLVERS)}")
    return config_json("lasso", alpha=float(alpha), solver=_SOLVERS[solver], tol=float(tol), max_iter=int(max_iter),
                       non_negative=bool(positive))


class SparseCoder(TransformerMixin, BaseEstimator):
    """Lasso codes over a fixed dictionary: ``argmin_w ½‖x − Dᵀw‖² + alpha‖w‖₁`` per row.

    The counterpart of ``sklearn.decomposition.SparseCoder(transform_algorithm="lasso_cd",
    transform_alpha=alpha)``, with the same objective. Like scikit-learn's, it is stateless:
    ``fit`` only validates, and ``transform`` works without it.

    Parameters
    ----------
    dictionary : array [n_components, n_features] with unit-norm rows (the atoms).
    alpha : float > 0, the L1 weight.
    positive : bool, constrain codes to be non-negative.
    solver : "active_set" (exact, default), "fista" or "ista".
    tol : relative duality-gap tolerance; max_iter : iteration cap per code.

    Attributes
    ----------
    n_components_, n_features_in_ : the dictionary's shape.
    """

    def __init__(self, dictionary: Any, *, alpha: float = 0.15, positive: bool = False, solver: str = "active_set",
                 tol: float = 1e-6, max_iter: int = 1000) -> None:
        self.dictionary = dictionary
        self.alpha = alpha
        self.positive = positive
        self.solver = solver
        self.tol = tol
        self.max_iter = max_iter

    def _D(self) -> np.ndarray:
        return as_array(self.dictionary, np.float32, "dictionary", 2, finite=True)

    @property
    def n_components_(self) -> int:
        """Number of atoms."""
        return int(np.shape(self.dictionary)[0])

    @property
    def n_features_in_(self) -> int:
        """Number of features of the input (the atoms' length)."""
        return int(np.shape(self.dictionary)[1])

    def fit(self, X: Any, y: Any = None) -> SparseCoder:
        """Validates X and the parameters (no learning); returns self."""
        self.transform(X)
        return self

    def transform(self, X: Any) -> np.ndarray:
        """Codes, float32 [n_samples, n_components]."""
        X = _X(self, X, reset=False)
        D = self._D()
        indptr, indices, values, _ = _drape.encode(
            D, X, _lasso_json(self.alpha, self.solver, self.tol, self.max_iter, self.positive))
        return _codes_dense(indptr, indices, values, X.shape[0], D.shape[0])

    def __sklearn_tags__(self) -> Any:
        tags = super().__sklearn_tags__()
        tags.requires_fit = False
        tags.transformer_tags.preserves_dtype = ["float32"]
        return tags


class DictionaryLearner(TransformerMixin, BaseEstimator):
    """Online dictionary learning (Mairal et al. 2009; paper refs [13], [14]).

    Minimises ``(1/N) Σ ½‖x_i − Dᵀw_i‖² + alpha‖w_i‖₁`` over unit-norm atoms by mini-batches;
    the counterpart of ``sklearn.decomposition.MiniBatchDictionaryLearning(alpha=alpha)``.
    ``transform`` codes with the same Lasso. After unpickling, ``partial_fit`` continues from
    ``components_`` with fresh sufficient statistics.

    Attributes
    ----------
    components_ : float32 [n_components, n_features]; n_features_in_; n_steps_ (mini-batches
    seen); batch_costs_ (mean objective of each mini-batch when it was coded).
    """

    def __init__(self, n_components: int = 1024, *, alpha: float = 0.15, batch_size: int = 256, n_passes: int = 1,
                 forgetting_factor: Optional[float] = None, shuffle: bool = True, positive: bool = False,
                 tol: float = 1e-6, max_iter: int = 1000, sweeps: int = 2, random_state: RandomState = None) -> None:
        self.n_components = n_components
        self.alpha = alpha
        self.batch_size = batch_size
        self.n_passes = n_passes
        self.forgetting_factor = forgetting_factor
        self.shuffle = shuffle
        self.positive = positive
        self.tol = tol
        self.max_iter = max_iter
        self.sweeps = sweeps
        self.random_state = random_state

    def _config(self) -> str:
        ff = None if self.forgetting_factor is None else float(self.forgetting_factor)
        return config_json("dictionary", n_atoms=int(self.n_components), batch_size=int(self.batch_size),
                           n_passes=int(self.n_passes), forgetting_factor=ff, shuffle=bool(self.shuffle),
                           non_negative=bool(self.positive), tol=float(self.tol), max_iter=int(self.max_iter),
                           sweeps=int(self.sweeps), seed=_seed(self.random_state), alpha=float(self.alpha))

    def _sync(self, learner: Any) -> None:
        self._learner = learner
        self.components_ = learner.codebook()
        self.n_steps_ = learner.n_steps
        self.batch_costs_ = np.asarray(learner.batch_costs)

    def fit(self, X: Any, y: Any = None) -> DictionaryLearner:
        """Learns the dictionary from X [n_samples, n_features]; returns self."""
        X = _X(self, X, reset=True)
        learner = _drape.DictionaryLearner(self._config())
        learner.fit(X)
        self._sync(learner)
        self.n_iter_ = int(self.n_passes)
        return self

    def partial_fit(self, X: Any, y: Any = None) -> DictionaryLearner:
        """One online step on the mini-batch X; returns self."""
        first = not hasattr(self, "components_")
        X = _X(self, X, reset=first)
        learner = getattr(self, "_learner", None)
        if learner is None:
            learner = _drape.DictionaryLearner(self._config(), None if first else self.components_)
        learner.partial_fit(X)
        self._sync(learner)
        return self

    def transform(self, X: Any) -> np.ndarray:
        """Lasso codes of X over ``components_``, float32 [n_samples, n_components]."""
        check_is_fitted(self)
        X = _X(self, X, reset=False)
        cfg = _lasso_json(self.alpha, "active_set", self.tol, self.max_iter, self.positive)
        indptr, indices, values, _ = _drape.encode(self.components_, X, cfg)
        return _codes_dense(indptr, indices, values, X.shape[0], self.components_.shape[0])

    def __getstate__(self) -> dict[str, Any]:
        state = dict(super().__getstate__())
        state.pop("_learner", None)  # its statistics are not serialisable; components_ is kept
        return state

    def __sklearn_tags__(self) -> Any:
        tags = super().__sklearn_tags__()
        tags.transformer_tags.preserves_dtype = ["float32"]
        return tags


class SpatialPyramidPooling(TransformerMixin, BaseEstimator):
    """Spatial pyramid max pooling (paper eq. 4, ScSPM): each sample of ``X`` is one image's
    ``(codes [n_i, k], positions [n_i, 2] in [0, 1]²)``; the output row is the concatenation
    of ``max |codes|`` over the cells of each pyramid level, L2-normalised.

    Its samples are variable-size pairs, not rows of a 2-D array, so scikit-learn's estimator
    checks (which feed 2-D arrays) do not apply; it declares so with
    ``input_tags.two_d_array = False``. It clones, pickles and sits in a ``Pipeline``.

    Attributes: ``n_features_in_`` (= k, the codebook size), ``n_features_out_``.
    """

    def __init__(self, levels: Sequence[int] = (1, 2, 4), normalize: bool = True) -> None:
        self.levels = levels
        self.normalize = normalize

    def _cfg(self) -> str:
        levels = [int(v) for v in self.levels]
        if not levels or min(levels) < 1:
            raise ValueError(f"levels = {list(self.levels)!r} must be a non-empty list of integers ≥ 1")
        return json.dumps({"levels": levels, "normalize": bool(self.normalize)})

    @staticmethod
    def _pairs(X: Any) -> list[tuple[Any, np.ndarray]]:
        try:
            items = list(X)
        except TypeError:
            raise TypeError("X must be a sequence of (codes, positions) pairs, one per image") from None
        out = []
        for i, item in enumerate(items):
            if not (isinstance(item, (tuple, list)) and len(item) == 2):
                raise TypeError(f"X[{i}] must be a (codes, positions) pair")
            codes = item[0] if hasattr(item[0], "tocsr") else as_array(item[0], np.float32, f"X[{i}] codes", 2,
                                                                        finite=True)
            out.append((codes, as_array(item[1], np.float32, f"X[{i}] positions", 2, finite=True)))
        if not out:
            raise ValueError("X has 0 images; at least one is required")
        return out

    def fit(self, X: Any, y: Any = None) -> SpatialPyramidPooling:
        """Records the codebook size k; returns self."""
        self._cfg()
        pairs = self._pairs(X)
        self.n_features_in_ = int(pairs[0][0].shape[1])
        self.n_features_out_ = sum(int(v) ** 2 for v in self.levels) * self.n_features_in_
        return self

    def transform(self, X: Any) -> np.ndarray:
        """Pooled vectors, float32 [n_images, Σ L² · k]."""
        check_is_fitted(self)
        cfg = self._cfg()
        rows = []
        for i, (codes, pos) in enumerate(self._pairs(X)):
            if codes.shape[1] != self.n_features_in_:
                raise ValueError(f"X[{i}] codes have {codes.shape[1]} atoms, but the pooling was fitted with "
                                 f"{self.n_features_in_}")
            if hasattr(codes, "tocsr"):
                c = codes.tocsr()
                rows.append(_drape.spatial_pyramid_pool_csr(
                    np.ascontiguousarray(c.indptr, dtype=np.int64), np.ascontiguousarray(c.indices, dtype=np.uint32),
                    np.ascontiguousarray(c.data, dtype=np.float32), int(c.shape[1]), pos, cfg))
            else:
                rows.append(_drape.spatial_pyramid_pool(codes, pos, cfg))
        return np.stack(rows)

    def __sklearn_tags__(self) -> Any:
        tags = super().__sklearn_tags__()
        tags.input_tags.two_d_array = False
        tags.transformer_tags.preserves_dtype = ["float32"]
        return tags


_LOSSES = {"hinge": "L1", "squared_hinge": "L2"}
_MULTI = {"ovr": "OneVsRest", "crammer_singer": "CrammerSinger"}


class LinearSVC(_RustModel, ClassifierMixin, BaseEstimator):
    """Linear SVM, LIBLINEAR's dual coordinate descent (Hsieh et al. 2008).

    ``min_w ½‖w‖² + C Σ ξ_i`` with hinge (``loss="hinge"``) or squared hinge loss, a bias
    feature of value ``intercept_scaling`` when ``fit_intercept``; one-vs-rest or
    Crammer–Singer. The counterpart of ``sklearn.svm.LinearSVC`` (note ``tol`` defaults to
    LIBLINEAR's dual tolerance 0.1; the intercept is regularised, as in LIBLINEAR).

    Attributes: ``classes_``, ``n_features_in_``, ``coef_`` [1 or n_classes, n_features],
    ``intercept_``, ``n_iter_``.
    """

    _rust_type = _drape.LinearSvm

    def __init__(self, C: float = 1.0, *, loss: str = "squared_hinge", fit_intercept: bool = True,
                 intercept_scaling: float = 1.0, tol: float = 0.1, max_iter: int = 1000, multi_class: str = "ovr",
                 random_state: RandomState = None) -> None:
        self.C = C
        self.loss = loss
        self.fit_intercept = fit_intercept
        self.intercept_scaling = intercept_scaling
        self.tol = tol
        self.max_iter = max_iter
        self.multi_class = multi_class
        self.random_state = random_state

    def _config(self) -> str:
        if self.loss not in _LOSSES:
            raise ValueError(f"loss = {self.loss!r} must be one of {sorted(_LOSSES)}")
        if self.multi_class not in _MULTI:
            raise ValueError(f"multi_class = {self.multi_class!r} must be one of {sorted(_MULTI)}")
        return config_json("linear_svm", c=float(self.C), loss=_LOSSES[self.loss],
                           bias=float(self.intercept_scaling) if self.fit_intercept else None,
                           tol=float(self.tol), max_iter=int(self.max_iter), seed=_seed(self.random_state),
                           multiclass=_MULTI[self.multi_class])

    def fit(self, X: Any, y: Any) -> LinearSVC:
        """Trains on X [n_samples, n_features], y [n_samples] (any labels); returns self."""
        X, y = validate_data(self, X, y, dtype=np.float32, order="C")
        classes, yi = _classes(y)
        m = _drape.LinearSvm(self._config())
        m.fit(X, yi)
        info = m.model()
        assert info is not None  # fitted
        W = np.array([mc["w"] for mc in info["machines"]], dtype=np.float64)
        d = X.shape[1]
        self.classes_ = classes
        self._model = m
        self.coef_ = W[:, :d]
        self.intercept_ = W[:, d] * info["bias"] if info["bias"] is not None else np.zeros(len(W))
        self.n_iter_ = max(mc["iterations"] for mc in info["machines"])
        return self

    def decision_function(self, X: Any) -> np.ndarray:
        """Decision values: [n] for two classes (> 0 ⇒ ``classes_[1]``), else [n, n_classes]."""
        check_is_fitted(self)
        dv = self._model.decision_function(_X(self, X, reset=False))
        return dv[:, 0] if dv.shape[1] == 1 else dv

    def predict(self, X: Any) -> np.ndarray:
        """Predicted labels."""
        check_is_fitted(self)
        return self.classes_[self._model.predict(_X(self, X, reset=False))]


def _ovr_from_ovo(dec: np.ndarray, n_classes: int) -> np.ndarray:
    """One-vs-rest scores from one-vs-one decision values (votes + bounded confidences),
    scikit-learn's ``decision_function_shape="ovr"`` transform."""
    n = dec.shape[0]
    votes = np.zeros((n, n_classes))
    conf = np.zeros((n, n_classes))
    k = 0
    for i in range(n_classes):
        for j in range(i + 1, n_classes):
            conf[:, i] += dec[:, k]
            conf[:, j] -= dec[:, k]
            votes[dec[:, k] > 0, i] += 1
            votes[dec[:, k] <= 0, j] += 1
            k += 1
    return votes + conf / (3 * (np.abs(conf) + 1))


def _gamma(gamma: Union[float, str], X: np.ndarray) -> float:
    if gamma == "scale":
        var = float(X.astype(np.float64).var())
        return 1.0 / (X.shape[1] * var) if var > 0 else 1.0
    if gamma == "auto":
        return 1.0 / X.shape[1]
    if isinstance(gamma, str) or not isinstance(gamma, numbers.Real) or not gamma > 0:
        raise ValueError(f"gamma = {gamma!r} must be 'scale', 'auto' or a positive float")
    return float(gamma)


class SVC(_RustModel, ClassifierMixin, BaseEstimator):
    """RBF-kernel SVM, ``K(x, z) = exp(−gamma ‖x − z‖²)``, trained by SMO with second-order
    working-set selection (LIBSVM), one-vs-one voting, optional Platt probabilities.

    The counterpart of ``sklearn.svm.SVC(kernel="rbf")``. ``gamma`` is a float, ``"scale"``
    (``1 / (n_features · X.var())``, scikit-learn's default) or ``"auto"`` (``1 / n_features``).
    ``predict_proba`` exists only with ``probability=True`` (as in scikit-learn).

    Attributes: ``classes_``, ``n_features_in_``, ``support_`` (training indices of the
    support vectors), ``n_support_total_``, ``_gamma``.
    """

    _rust_type = _drape.RbfSvm

    def __init__(self, C: float = 1.0, *, gamma: Union[float, str] = "scale", tol: float = 1e-3,
                 shrinking: bool = True, probability: bool = False, cache_size: float = 200.0,
                 decision_function_shape: str = "ovr", random_state: RandomState = None) -> None:
        self.C = C
        self.gamma = gamma
        self.tol = tol
        self.shrinking = shrinking
        self.probability = probability
        self.cache_size = cache_size
        self.decision_function_shape = decision_function_shape
        self.random_state = random_state

    def fit(self, X: Any, y: Any) -> SVC:
        """Trains on X [n_samples, n_features], y [n_samples]; returns self."""
        if self.decision_function_shape not in ("ovr", "ovo"):
            raise ValueError(f"decision_function_shape = {self.decision_function_shape!r} must be 'ovr' or 'ovo'")
        X, y = validate_data(self, X, y, dtype=np.float32, order="C")
        classes, yi = _classes(y)
        g = _gamma(self.gamma, X)
        cfg = config_json("rbf_svm", c=float(self.C), gamma=g, cache_mb=float(self.cache_size),
                          tol=float(self.tol), shrinking=bool(self.shrinking), probability=bool(self.probability),
                          seed=_seed(self.random_state))
        m = _drape.RbfSvm(cfg)
        m.fit(X, yi)
        self.classes_ = classes
        self._gamma = g
        self._model = m
        support = m.support_indices()
        assert support is not None  # fitted
        self.support_ = support
        self.n_support_total_ = len(support)
        return self

    def decision_function(self, X: Any) -> np.ndarray:
        """[n] for two classes (> 0 ⇒ ``classes_[1]``); else [n, n_classes] ("ovr") or
        [n, n_pairs] ("ovo", pairs (0,1), (0,2), …, > 0 favours the first class)."""
        check_is_fitted(self)
        dec = self._model.decision_function(_X(self, X, reset=False))
        k = len(self.classes_)
        if k == 2:
            return -dec[:, 0]
        return dec if self.decision_function_shape == "ovo" else _ovr_from_ovo(dec, k)

    def predict(self, X: Any) -> np.ndarray:
        """Predicted labels (one-vs-one voting)."""
        check_is_fitted(self)
        return self.classes_[self._model.predict(_X(self, X, reset=False))]

    def _has_proba(self) -> bool:
        if not self.probability:
            raise AttributeError("predict_proba is not available when probability=False")
        return True

    @available_if(_has_proba)
    def predict_proba(self, X: Any) -> np.ndarray:
        """Class probabilities [n, n_classes] (Platt sigmoids + pairwise coupling); exists only
        with ``probability=True``."""
        check_is_fitted(self)
        return self._model.predict_proba(_X(self, X, reset=False))

    @available_if(_has_proba)
    def predict_log_proba(self, X: Any) -> np.ndarray:
        """``log(predict_proba(X))``."""
        with np.errstate(divide="ignore"):
            return np.log(self.predict_proba(X))


@dataclass(frozen=True)
class GroupDecision:
    """The two-layer answer for one grasp (group of images).

    ``category``: the winning category, or None when its vote share is below the threshold
    (undecided: regrasp); ``label``: the grasp point label (1-based; None when undecided or when
    the classifier was trained on categories only); ``vote_share``: the leading category's share
    of the images' votes; ``image_categories`` / ``image_labels``: the per-image predictions of
    layer 1 and (for the decided category) layer 2.
    """

    category: Any
    label: Optional[int]
    vote_share: float
    image_categories: np.ndarray
    image_labels: np.ndarray


class TwoLayerClassifier(_RustModel, ClassifierMixin, BaseEstimator):
    """The paper's two-layer classifier (Fig. 5, §IV-D).

    Layer 1: an RBF SVM over garment categories; every image of a grasp votes and the winner is
    accepted when its share reaches ``vote_threshold`` (else undecided — regrasp). Layer 2: per
    category a linear SVM over grasp point labels; the per-image labels are reduced to one by
    Algorithm 1 with the category's ``geometry`` table (stopping threshold ``xi``).

    Samples are images: ``X`` [n_images, n_features]. ``y`` is either [n_images, 2] rows of
    ``(category, label)`` (categories of any type, grasp point labels 1-based ints; both layers
    are trained and ``geometry`` maps every category to its label coordinates [L, 3], row
    ``l − 1`` for label ``l``) or [n_images] categories only (layer 1 and the vote). ``groups``
    [n_images] says which images belong to one grasp: ``predict(X, groups=g)`` votes within each
    group and gives every image its group's answer; without ``groups`` every image is its own
    grasp. Undecided grasps are predicted as None (an object array). ``fit`` accepts ``groups`` so
    that the same metadata can be routed to ``fit``, ``predict`` and ``score`` (training itself is
    per image); with scikit-learn's metadata routing enabled, ``set_score_request(groups=True)``
    makes ``cross_val_score`` / ``GridSearchCV`` score whole grasps.

    Attributes: ``classes_`` (categories), ``n_features_in_``, ``n_outputs_`` (2 with labels,
    1 for categories only).
    """

    _rust_type = _drape.TwoLayer

    def __init__(self, geometry: Optional[Mapping[Any, Any]] = None, *, C1: float = 1.0,
                 gamma: Union[float, str] = 1.0, C2: float = 1.0, vote_threshold: float = 0.6, xi: float = 0.01,
                 layer1_columns: Optional[tuple[int, int]] = None, random_state: RandomState = None) -> None:
        self.geometry = geometry
        self.C1 = C1
        self.gamma = gamma
        self.C2 = C2
        self.vote_threshold = vote_threshold
        self.xi = xi
        self.layer1_columns = layer1_columns
        self.random_state = random_state

    def _config(self, X: np.ndarray) -> str:
        seed = _seed(self.random_state)
        feats: Any = "Same"
        X1 = X
        if self.layer1_columns is not None:
            start, length = (int(v) for v in self.layer1_columns)
            feats = {"Columns": {"start": start, "len": length}}
            X1 = X[:, start:start + length]
        gamma = _gamma(self.gamma, X1)
        self._gamma = gamma
        return config_json("two_layer", layer1={"c": float(self.C1), "gamma": gamma, "seed": seed},
                           layer2={"c": float(self.C2), "seed": seed}, vote_threshold=float(self.vote_threshold),
                           xi=float(self.xi), layer1_features=feats)

    @staticmethod
    def _groups(groups: Any, n: int) -> Optional[np.ndarray]:
        if groups is None:
            return None
        g = np.asarray(groups)
        if g.ndim != 1 or g.shape[0] != n:
            raise ValueError(f"groups must be 1-D with one entry per sample ({n}), got shape {g.shape}")
        return g

    def fit(self, X: Any, y: Any, groups: Any = None) -> TwoLayerClassifier:
        """Trains both layers (or layer 1 only for category-only ``y``); returns self."""
        X, y = validate_data(self, X, y, dtype=np.float32, order="C", multi_output=True)
        self._groups(groups, X.shape[0])
        if y.ndim == 2 and y.shape[1] == 1:
            y = y[:, 0]
        if y.ndim == 1:
            cats, labels = y, None
        elif y.ndim == 2 and y.shape[1] == 2:
            cats, labels = y[:, 0], y[:, 1]
        else:
            raise ValueError(f"y must be [n_samples] categories or [n_samples, 2] (category, label) rows, got shape "
                             f"{y.shape}")
        classes, cat = _classes(cats)
        if labels is None:
            lab = np.ones(len(cat), dtype=np.uint32)
            geo = [np.zeros((1, 3))] * len(classes)
        else:
            lab = as_array(np.asarray(labels).astype(np.float64), np.uint32, "y[:, 1] (grasp point labels)", 1)
            if self.geometry is None:
                raise ValueError("geometry must map every category to its label coordinates [L, 3] when y has "
                                 "grasp point labels")
            missing = [c for c in classes if c not in self.geometry]
            if missing:
                raise ValueError(f"geometry lacks categories {missing!r}")
            geo = [as_array(self.geometry[c], np.float64, f"geometry[{c!r}]", 2, finite=True) for c in classes]
        m = _drape.TwoLayer(self._config(X))
        m.fit(X, cat, lab, geo)
        self.classes_ = classes
        self.n_outputs_ = 1 if labels is None else 2
        self._model = m
        return self

    def predict_groups(self, X: Any, groups: Any = None) -> tuple[np.ndarray, list[GroupDecision]]:
        """``(group ids, one GroupDecision per group)``; the ids in order of first appearance
        (without ``groups``, every image is its own group)."""
        check_is_fitted(self)
        X = _X(self, X, reset=False)
        g = self._groups(groups, X.shape[0])
        if g is None:
            ids, inverse = np.arange(X.shape[0]), np.arange(X.shape[0])
            order = inverse
        else:
            _, first, inverse = np.unique(g, return_index=True, return_inverse=True)
            # Renumber the groups in order of first appearance.
            rank = np.empty(len(first), dtype=np.int64)
            rank[np.argsort(first, kind="stable")] = np.arange(len(first))
            inverse = rank[inverse]
            ids = g[np.sort(first)]
            order = np.argsort(inverse, kind="stable")
        counts = np.bincount(inverse, minlength=len(ids))
        offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        cat, lab, share, img_cat, img_lab = self._model.predict_groups(np.ascontiguousarray(X[order]), offsets)
        out = []
        for j in range(len(ids)):
            a, b = offsets[j], offsets[j + 1]
            c = None if cat[j] < 0 else self.classes_[cat[j]]
            label = None if (cat[j] < 0 or self.n_outputs_ == 1) else int(lab[j])
            out.append(GroupDecision(c, label, float(share[j]), self.classes_[img_cat[a:b]],
                                     img_lab[a:b] if self.n_outputs_ == 2 else np.zeros(0, np.uint32)))
        return ids, out

    def predict_group(self, X: Any) -> GroupDecision:
        """The answer for one grasp from its images' features [m, n_features]."""
        check_is_fitted(self)
        X = _X(self, X, reset=False)
        return self.predict_groups(X, np.zeros(X.shape[0], dtype=np.int64))[1][0]

    def predict(self, X: Any, groups: Any = None) -> np.ndarray:
        """Per image, its grasp's answer: [n] categories, or [n, 2] (category, label) rows when
        trained with labels; None for undecided grasps (then the array has dtype object)."""
        X = _X(self, X, reset=False)
        ids, decisions = self.predict_groups(X, groups)
        n = X.shape[0]
        if groups is None:
            inverse = np.arange(n)
        else:
            lookup = {k: i for i, k in enumerate(ids.tolist())}
            inverse = np.array([lookup[k] for k in np.asarray(groups).tolist()], dtype=np.int64)
        undecided = any(d.category is None for d in decisions)
        if self.n_outputs_ == 1:
            cats = np.array([d.category for d in decisions], dtype=object if undecided else self.classes_.dtype)
            return cats[inverse]
        rows = np.empty((len(decisions), 2), dtype=object)
        for j, d in enumerate(decisions):
            rows[j] = (d.category, d.label)
        return rows[inverse]

    def score(self, X: Any, y: Any, groups: Any = None, sample_weight: Any = None) -> float:
        """Fraction of images whose grasp's answer is right (category, and label when ``y`` has
        labels); undecided grasps count as wrong."""
        pred = self.predict(X, groups)
        y = np.asarray(y, dtype=object)
        if y.ndim == 2 and y.shape[1] == 1:
            y = y[:, 0]
        if pred.ndim == 2:
            truth = np.stack([y[:, 0], y[:, 1].astype(np.int64)], axis=1) if y.ndim == 2 else None
            if truth is None:
                raise ValueError("y must be [n_samples, 2] (category, label) rows for a classifier trained with labels")
            ok = np.array([p[0] == t[0] and p[1] is not None and int(p[1]) == int(t[1]) for p, t in zip(pred, truth)])
        else:
            ok = np.array([p is not None and p == t for p, t in zip(pred, y)])
        return float(np.average(ok, weights=sample_weight))

    def __sklearn_tags__(self) -> Any:
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        return tags


_WIDTH = ("the dictionary fixes n_features; the check feeds data of another width, which is refused with "
          "ValueError (scikit-learn's own SparseCoder is run by its suite with a dictionary per check)")

#: scikit-learn estimator checks that cannot apply, with the reason, by estimator class name.
EXPECTED_FAILED_CHECKS: dict[str, dict[str, str]] = {
    "SparseCoder": {
        **{c: _WIDTH for c in (
            "check_estimators_overwrite_params", "check_estimators_fit_returns_self", "check_readonly_memmap_input",
            "check_n_features_in_after_fitting", "check_positive_only_tag_during_fit", "check_estimators_dtypes",
            "check_dtype_object", "check_transformers_unfitted_stateless", "check_fit2d_1sample",
            "check_fit2d_1feature", "check_fit_idempotent", "check_fit_check_is_fitted")},
        "check_n_features_in": "stateless: n_features_in_ is the dictionary's width, known before fit (as in "
                               "scikit-learn's SparseCoder)",
        "check_transformer_n_iter": "stateless: fit iterates nothing, so there is no n_iter_; max_iter caps the "
                                    "solver of each code in transform",
    },
    "TwoLayerClassifier": {
        "check_classifier_multioutput": "y has exactly two outputs with fixed roles, (category, grasp point label "
                                        "within it); the check's independent outputs (three columns) have no "
                                        "meaning for it",
    },
}


def expected_failed_checks(estimator: Any) -> dict[str, str]:
    """The scikit-learn checks of ``estimator`` that cannot apply, with the reason (for
    ``parametrize_with_checks(..., expected_failed_checks=expected_failed_checks)``)."""
    return dict(EXPECTED_FAILED_CHECKS.get(type(estimator).__name__, {}))
