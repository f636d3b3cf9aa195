"""scikit-learn-compatible estimators over drape's Rust stages.

Each class follows the scikit-learn estimator contract: hyper-parameters are the keyword
arguments of ``__init__`` stored unchanged (so ``get_params``/``set_params``/``clone`` and
``GridSearchCV`` work), ``fit`` returns ``self``, learned attributes end in ``_``
(``classes_``, ``n_features_in_``, ...), input is validated (``TypeError`` for non-numeric
input, ``ValueError`` for shapes, NaN/inf and unfitted use), and fitted estimators pickle (the
Rust model travels as JSON). ``BaseEstimator`` and the mixins come from scikit-learn when it is
importable; otherwise minimal equivalents are used.

* :class:`SparseCoder` — Lasso codes over a fixed dictionary (scikit-learn ``SparseCoder``).
* :class:`DictionaryLearner` — online dictionary learning (``MiniBatchDictionaryLearning``).
* :class:`SpatialPyramidPooling` — per-image (codes, positions) → pooled pyramid vector.
* :class:`LinearSVC` — LIBLINEAR-style linear SVM (``sklearn.svm.LinearSVC``).
* :class:`SVC` — RBF-kernel SVM, one-vs-one (``sklearn.svm.SVC(kernel="rbf")``).
* :class:`TwoLayerClassifier` — the paper's two-layer category / grasp point classifier.
"""

from __future__ import annotations

import inspect
import json
from typing import Any, Mapping, Sequence

import numpy as np

from . import _drape
from ._arrays import as_array
from ._config import config_json

try:  # scikit-learn is optional at import time
    from sklearn.base import BaseEstimator, ClassifierMixin, TransformerMixin
    from sklearn.exceptions import NotFittedError
except ImportError:  # pragma: no cover - exercised only without scikit-learn
    class NotFittedError(ValueError, AttributeError):
        """Estimator used before ``fit``."""

    class BaseEstimator:  # minimal get_params/set_params
        @classmethod
        def _get_param_names(cls) -> list[str]:
            sig = inspect.signature(cls.__init__)
            return [p for p in sig.parameters if p != "self"]

        def get_params(self, deep: bool = True) -> dict[str, Any]:
            return {k: getattr(self, k) for k in self._get_param_names()}

        def set_params(self, **params: Any) -> "BaseEstimator":
            for k, v in params.items():
                if k not in self._get_param_names():
                    raise ValueError(f"invalid parameter {k!r} for {type(self).__name__}")
                setattr(self, k, v)
            return self

        def __getstate__(self) -> dict[str, Any]:
            return dict(self.__dict__)

        def __setstate__(self, state: dict[str, Any]) -> None:
            self.__dict__.update(state)

    class ClassifierMixin:
        def score(self, X: Any, y: Any) -> float:
            return float(np.mean(self.predict(X) == np.asarray(y)))

    class TransformerMixin:
        def fit_transform(self, X: Any, y: Any = None, **kw: Any) -> Any:
            return self.fit(X, y, **kw).transform(X)

__all__ = ["SparseCoder", "DictionaryLearner", "SpatialPyramidPooling", "LinearSVC", "SVC", "TwoLayerClassifier", "NotFittedError"]


def _check_X(X: Any, name: str = "X") -> np.ndarray:
    a = as_array(X, np.float32, name, 2, finite=True)
    if a.shape[0] == 0:
        raise ValueError(f"{name} has 0 samples; at least one is required")
    if a.shape[1] == 0:
        raise ValueError(f"{name} has 0 features; at least one is required")
    return a


def _check_fitted(est: Any, attr: str) -> None:
    if not hasattr(est, attr):
        raise NotFittedError(f"This {type(est).__name__} instance is not fitted yet; call fit first.")


def _check_n_features(est: Any, X: np.ndarray) -> None:
    if X.shape[1] != est.n_features_in_:
        raise ValueError(
            f"X has {X.shape[1]} features, but {type(est).__name__} is expecting {est.n_features_in_} features as input."
        )


def _encode_y(y: Any, n: int) -> tuple[np.ndarray, np.ndarray]:
    y = np.asarray(y)
    if y.ndim != 1:
        if y.ndim == 2 and y.shape[1] == 1:
            y = y.ravel()
        else:
            raise ValueError(f"y must be 1-D, got shape {y.shape}")
    if y.shape[0] != n:
        raise ValueError(f"X has {n} samples but y has {y.shape[0]}")
    if y.dtype.kind == "f" and not np.isfinite(y).all():
        raise ValueError("y contains NaN or infinity")
    classes, yi = np.unique(y, return_inverse=True)
    if len(classes) < 2:
        raise ValueError(f"y has a single class ({classes[0]!r}); at least two are needed")
    return classes, yi.astype(np.uint32)


class _RustModel:
    """Pickling of the Rust model held in ``_model``: its JSON text travels instead."""

    _rust_type: Any = None

    def __getstate__(self) -> dict[str, Any]:
        state = super().__getstate__() if hasattr(super(), "__getstate__") else dict(self.__dict__)
        state = dict(state)
        if "_model" in state:
            state["_model"] = state["_model"].to_json()
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        state = dict(state)
        if "_model" in state and isinstance(state["_model"], str):
            state["_model"] = self._rust_type.from_json(state["_model"])
        if hasattr(super(), "__setstate__"):
            super().__setstate__(state)
        else:
            self.__dict__.update(state)


def _codes_dense(indptr: np.ndarray, indices: np.ndarray, values: np.ndarray, n: int, k: int) -> np.ndarray:
    out = np.zeros((n, k), dtype=np.float32)
    rows = np.repeat(np.arange(n), np.diff(indptr))
    out[rows, indices] = values
    return out


_SOLVERS = {"active_set": "ActiveSet", "fista": "Fista", "ista": "Ista"}


class SparseCoder(TransformerMixin, BaseEstimator):
    """Lasso codes over a fixed dictionary: ``argmin_w ½‖x − Dᵀw‖² + alpha‖w‖₁`` per row.

    The counterpart of ``sklearn.decomposition.SparseCoder(transform_algorithm="lasso_cd",
    transform_alpha=alpha)``; same objective (scikit-learn's ``alpha`` is drape's ``lambda``).

    Parameters
    ----------
    dictionary : array [k, d] with unit-norm rows (the atoms).
    alpha : float > 0, the L1 weight.
    positive : bool, constrain codes to be non-negative.
    solver : "active_set" (exact, default), "fista" or "ista".
    tol : relative duality-gap tolerance; max_iter : iteration cap per code.

    Attributes
    ----------
    components_ : float32 [k, d]; n_features_in_ : d.
    """

    def __init__(self, dictionary: Any = None, alpha: float = 0.15, positive: bool = False,
                 solver: str = "active_set", tol: float = 1e-6, max_iter: int = 1000) -> None:
        self.dictionary = dictionary
        self.alpha = alpha
        self.positive = positive
        self.solver = solver
        self.tol = tol
        self.max_iter = max_iter

    def _lasso(self) -> str:
        if self.solver not in _SOLVERS:
            raise ValueError(f"solver = {self.solver!r} must be one of {sorted(_SOLVERS)}")
        return config_json("lasso", **{"lambda": float(self.alpha), "solver": _SOLVERS[self.solver],
                                       "tol": float(self.tol), "max_iter": int(self.max_iter),
                                       "non_negative": bool(self.positive)})

    def fit(self, X: Any, y: Any = None) -> "SparseCoder":
        """Validates the dictionary and the parameters (no learning); returns self."""
        if self.dictionary is None:
            raise ValueError("dictionary must be given (an array [k, d] of unit-norm atoms)")
        D = as_array(self.dictionary, np.float32, "dictionary", 2, finite=True)
        X = _check_X(X)
        if X.shape[1] != D.shape[1]:
            raise ValueError(f"X has {X.shape[1]} features but the dictionary atoms have {D.shape[1]}")
        self._lasso()
        self.components_ = D
        self.n_features_in_ = D.shape[1]
        return self

    def transform(self, X: Any) -> np.ndarray:
        """Codes, float32 [n, k]."""
        if not hasattr(self, "components_"):
            self.fit(X)
        X = _check_X(X)
        _check_n_features(self, X)
        indptr, indices, values, _ = _drape.encode(self.components_, X, self._lasso())
        return _codes_dense(indptr, indices, values, X.shape[0], self.components_.shape[0])


class DictionaryLearner(TransformerMixin, BaseEstimator):
    """Online dictionary learning (Mairal et al. 2009; paper refs [13], [14]).

    Minimises ``(1/N) Σ ½‖x_i − Dᵀw_i‖² + alpha‖w_i‖₁`` over unit-norm atoms by mini-batches;
    the counterpart of ``sklearn.decomposition.MiniBatchDictionaryLearning(alpha=alpha)``.
    ``transform`` codes with the same Lasso. After unpickling, ``partial_fit`` continues from
    ``components_`` with fresh sufficient statistics.

    Attributes
    ----------
    components_ : float32 [n_components, d]; n_features_in_; n_steps_ (mini-batches seen);
    batch_costs_ (mean objective of each mini-batch when coded).
    """

    def __init__(self, n_components: int = 1024, alpha: float = 0.15, batch_size: int = 256, n_passes: int = 1,
                 forgetting_factor: float | None = None, shuffle: bool = True, positive: bool = False,
                 tol: float = 1e-6, max_iter: int = 1000, sweeps: int = 2, random_state: int | None = 0) -> None:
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
        seed = 0 if self.random_state is None else int(self.random_state)
        return config_json("dictionary", n_atoms=int(self.n_components), batch_size=int(self.batch_size),
                           n_passes=int(self.n_passes), forgetting_factor=self.forgetting_factor,
                           shuffle=bool(self.shuffle), non_negative=bool(self.positive), tol=float(self.tol),
                           max_iter=int(self.max_iter), sweeps=int(self.sweeps), seed=seed,
                           **{"lambda": float(self.alpha)})

    def _sync(self, learner: Any) -> None:
        self._learner = learner
        self.components_ = learner.codebook()
        self.n_features_in_ = self.components_.shape[1]
        self.n_steps_ = learner.n_steps
        self.batch_costs_ = np.asarray(learner.batch_costs)

    def fit(self, X: Any, y: Any = None) -> "DictionaryLearner":
        """Learns the dictionary from X [n, d]; returns self."""
        X = _check_X(X)
        learner = _drape.DictionaryLearner(self._config())
        learner.fit(X)
        self._sync(learner)
        return self

    def partial_fit(self, X: Any, y: Any = None) -> "DictionaryLearner":
        """One online step on the mini-batch X; returns self."""
        X = _check_X(X)
        learner = getattr(self, "_learner", None)
        if learner is None:
            init = getattr(self, "components_", None)
            learner = _drape.DictionaryLearner(self._config(), init)
        elif X.shape[1] != self.n_features_in_:
            _check_n_features(self, X)
        learner.partial_fit(X)
        self._sync(learner)
        return self

    def transform(self, X: Any) -> np.ndarray:
        """Lasso codes of X over ``components_``, float32 [n, n_components]."""
        _check_fitted(self, "components_")
        X = _check_X(X)
        _check_n_features(self, X)
        cfg = config_json("lasso", **{"lambda": float(self.alpha), "tol": float(self.tol),
                                      "max_iter": int(self.max_iter), "non_negative": bool(self.positive)})
        indptr, indices, values, _ = _drape.encode(self.components_, X, cfg)
        return _codes_dense(indptr, indices, values, X.shape[0], self.components_.shape[0])

    def __getstate__(self) -> dict[str, Any]:
        state = dict(super().__getstate__())
        state.pop("_learner", None)  # its statistics are not serialisable; components_ is kept
        return state


class SpatialPyramidPooling(TransformerMixin, BaseEstimator):
    """Spatial pyramid max pooling (paper eq. 4, ScSPM): each sample of ``X`` is one image's
    ``(codes [n_i, k], positions [n_i, 2] in [0, 1]²)``; the output row is the concatenation
    of ``max |codes|`` over the cells of each pyramid level, L2-normalised.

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
            out.append((item[0], as_array(item[1], np.float32, f"X[{i}] positions", 2, finite=True)))
        if not out:
            raise ValueError("X has 0 images; at least one is required")
        return out

    def fit(self, X: Any, y: Any = None) -> "SpatialPyramidPooling":
        """Records the codebook size k; returns self."""
        cfg = self._cfg()
        pairs = self._pairs(X)
        self.n_features_in_ = int(pairs[0][0].shape[1])
        self.n_features_out_ = sum(int(v) ** 2 for v in self.levels) * self.n_features_in_
        self._cfg_json = cfg
        return self

    def transform(self, X: Any) -> np.ndarray:
        """Pooled vectors, float32 [n_images, Σ L² · k]."""
        _check_fitted(self, "n_features_in_")
        cfg = self._cfg()
        rows = []
        for i, (codes, pos) in enumerate(self._pairs(X)):
            if codes.shape[1] != self.n_features_in_:
                raise ValueError(f"X[{i}] codes have {codes.shape[1]} atoms, but the pooling was fitted with {self.n_features_in_}")
            if hasattr(codes, "tocsr"):
                c = codes.tocsr()
                rows.append(_drape.spatial_pyramid_pool_csr(
                    np.ascontiguousarray(c.indptr, dtype=np.int64), np.ascontiguousarray(c.indices, dtype=np.uint32),
                    np.ascontiguousarray(c.data, dtype=np.float32), int(c.shape[1]), pos, cfg))
            else:
                rows.append(_drape.spatial_pyramid_pool(as_array(codes, np.float32, f"X[{i}] codes", 2, finite=True), pos, cfg))
        return np.stack(rows)


_LOSSES = {"hinge": "L1", "squared_hinge": "L2"}
_MULTI = {"ovr": "OneVsRest", "crammer_singer": "CrammerSinger"}


class LinearSVC(_RustModel, ClassifierMixin, BaseEstimator):
    """Linear SVM, LIBLINEAR's dual coordinate descent (Hsieh et al. 2008).

    ``min_w ½‖w‖² + C Σ ξ_i`` with hinge (``loss="hinge"``) or squared hinge loss, a bias
    feature of value ``intercept_scaling`` when ``fit_intercept``; one-vs-rest or
    Crammer–Singer. The counterpart of ``sklearn.svm.LinearSVC`` (note ``tol`` defaults to
    LIBLINEAR's dual tolerance 0.1; the intercept is regularised, as in LIBLINEAR).

    Attributes: ``classes_``, ``n_features_in_``, ``coef_`` [1 or n_classes, d],
    ``intercept_``, ``n_iter_``.
    """

    _rust_type = _drape.LinearSvm

    def __init__(self, C: float = 1.0, loss: str = "squared_hinge", fit_intercept: bool = True,
                 intercept_scaling: float = 1.0, tol: float = 0.1, max_iter: int = 1000,
                 multi_class: str = "ovr", random_state: int | None = 0) -> None:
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
                           tol=float(self.tol), max_iter=int(self.max_iter),
                           seed=0 if self.random_state is None else int(self.random_state),
                           multiclass=_MULTI[self.multi_class])

    def fit(self, X: Any, y: Any) -> "LinearSVC":
        """Trains on X [n, d], y [n] (any labels); returns self."""
        X = _check_X(X)
        self.classes_, yi = _encode_y(y, X.shape[0])
        m = _drape.LinearSvm(self._config())
        m.fit(X, yi)
        self._model = m
        self.n_features_in_ = X.shape[1]
        info = m.model()
        W = np.array([mc["w"] for mc in info["machines"]], dtype=np.float64)
        d = X.shape[1]
        self.coef_ = W[:, :d]
        self.intercept_ = W[:, d] * info["bias"] if info["bias"] is not None else np.zeros(len(W))
        self.n_iter_ = max(mc["iterations"] for mc in info["machines"])
        return self

    def decision_function(self, X: Any) -> np.ndarray:
        """Decision values: [n] for two classes (> 0 ⇒ ``classes_[1]``), else [n, n_classes]."""
        _check_fitted(self, "_model")
        X = _check_X(X)
        _check_n_features(self, X)
        dv = self._model.decision_function(X)
        return dv[:, 0] if dv.shape[1] == 1 else dv

    def predict(self, X: Any) -> np.ndarray:
        """Predicted labels."""
        _check_fitted(self, "_model")
        X = _check_X(X)
        _check_n_features(self, X)
        return self.classes_[self._model.predict(X)]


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


class SVC(_RustModel, ClassifierMixin, BaseEstimator):
    """RBF-kernel SVM, ``K(x, z) = exp(−gamma ‖x − z‖²)``, trained by SMO with second-order
    working-set selection (LIBSVM), one-vs-one voting, optional Platt probabilities.

    The counterpart of ``sklearn.svm.SVC(kernel="rbf")``. ``gamma`` is a float, ``"scale"``
    (``1 / (d · X.var())``, scikit-learn's default) or ``"auto"`` (``1 / d``).

    Attributes: ``classes_``, ``n_features_in_``, ``support_`` (training indices of the
    support vectors), ``n_support_total_``, ``_gamma``.
    """

    _rust_type = _drape.RbfSvm

    def __init__(self, C: float = 1.0, gamma: float | str = "scale", tol: float = 1e-3, shrinking: bool = True,
                 probability: bool = False, cache_size: float = 200.0, decision_function_shape: str = "ovr",
                 random_state: int | None = 0) -> None:
        self.C = C
        self.gamma = gamma
        self.tol = tol
        self.shrinking = shrinking
        self.probability = probability
        self.cache_size = cache_size
        self.decision_function_shape = decision_function_shape
        self.random_state = random_state

    def _resolve_gamma(self, X: np.ndarray) -> float:
        if self.gamma == "scale":
            var = float(X.astype(np.float64).var())
            return 1.0 / (X.shape[1] * var) if var > 0 else 1.0
        if self.gamma == "auto":
            return 1.0 / X.shape[1]
        if isinstance(self.gamma, str):
            raise ValueError(f"gamma = {self.gamma!r} must be 'scale', 'auto' or a positive float")
        return float(self.gamma)

    def fit(self, X: Any, y: Any) -> "SVC":
        """Trains on X [n, d], y [n]; returns self."""
        if self.decision_function_shape not in ("ovr", "ovo"):
            raise ValueError(f"decision_function_shape = {self.decision_function_shape!r} must be 'ovr' or 'ovo'")
        X = _check_X(X)
        self.classes_, yi = _encode_y(y, X.shape[0])
        self._gamma = self._resolve_gamma(X)
        cfg = config_json("rbf_svm", c=float(self.C), gamma=self._gamma, cache_mb=float(self.cache_size),
                          tol=float(self.tol), shrinking=bool(self.shrinking), probability=bool(self.probability),
                          seed=0 if self.random_state is None else int(self.random_state))
        m = _drape.RbfSvm(cfg)
        m.fit(X, yi)
        self._model = m
        self.n_features_in_ = X.shape[1]
        self.support_ = m.support_indices()
        self.n_support_total_ = len(self.support_)
        return self

    def decision_function(self, X: Any) -> np.ndarray:
        """[n] for two classes (> 0 ⇒ ``classes_[1]``); else [n, n_classes] ("ovr") or
        [n, n_pairs] ("ovo", pairs (0,1), (0,2), …, > 0 favours the first class)."""
        _check_fitted(self, "_model")
        X = _check_X(X)
        _check_n_features(self, X)
        dec = self._model.decision_function(X)
        k = len(self.classes_)
        if k == 2:
            return -dec[:, 0]
        return dec if self.decision_function_shape == "ovo" else _ovr_from_ovo(dec, k)

    def predict(self, X: Any) -> np.ndarray:
        """Predicted labels (one-vs-one voting)."""
        _check_fitted(self, "_model")
        X = _check_X(X)
        _check_n_features(self, X)
        return self.classes_[self._model.predict(X)]

    def predict_proba(self, X: Any) -> np.ndarray:
        """Class probabilities [n, n_classes] (Platt sigmoids + pairwise coupling); requires
        ``probability=True``."""
        if not self.probability:
            raise AttributeError("predict_proba is not available when probability=False")
        _check_fitted(self, "_model")
        X = _check_X(X)
        _check_n_features(self, X)
        return self._model.predict_proba(X)


class TwoLayerClassifier(_RustModel, BaseEstimator):
    """The paper's two-layer classifier (Fig. 5, §IV-D).

    Layer 1: an RBF SVM over garment categories; every image of a grasp votes and the winner is
    accepted when its share reaches ``vote_threshold`` (else undecided — regrasp). Layer 2: per
    category a linear SVM over grasp point labels; the per-image labels are reduced to one by
    Algorithm 1 with the category's geometry table (stopping threshold ``xi``).

    ``fit(X, y, geometry)``: ``X`` [n, d] image features, ``y`` [n, 2] rows of ``(category,
    label)`` (categories of any type, labels 1-based ints), ``geometry`` a mapping category →
    label coordinates [L, 3] (row ``l − 1`` for label ``l``). ``predict_group(X)`` answers one
    grasp from its images; ``predict(groups)`` answers many.

    Attributes: ``classes_`` (categories), ``n_features_in_``.
    """

    _rust_type = _drape.TwoLayer

    def __init__(self, C1: float = 1.0, gamma: float = 1.0, C2: float = 1.0, vote_threshold: float = 0.6,
                 xi: float = 0.01, layer1_columns: tuple[int, int] | None = None, random_state: int | None = 0) -> None:
        self.C1 = C1
        self.gamma = gamma
        self.C2 = C2
        self.vote_threshold = vote_threshold
        self.xi = xi
        self.layer1_columns = layer1_columns
        self.random_state = random_state

    def _config(self) -> str:
        seed = 0 if self.random_state is None else int(self.random_state)
        feats: Any = "Same"
        if self.layer1_columns is not None:
            start, length = self.layer1_columns
            feats = {"Columns": {"start": int(start), "len": int(length)}}
        return config_json("two_layer", layer1={"c": float(self.C1), "gamma": float(self.gamma), "seed": seed},
                           layer2={"c": float(self.C2), "seed": seed}, vote_threshold=float(self.vote_threshold),
                           xi=float(self.xi), layer1_features=feats)

    def fit(self, X: Any, y: Any, geometry: Mapping[Any, Any]) -> "TwoLayerClassifier":
        """Trains both layers; returns self."""
        X = _check_X(X)
        y = np.asarray(y)
        if y.ndim != 2 or y.shape[1] != 2:
            raise ValueError(f"y must be [n, 2] rows of (category, label), got shape {y.shape}")
        if y.shape[0] != X.shape[0]:
            raise ValueError(f"X has {X.shape[0]} samples but y has {y.shape[0]}")
        self.classes_, cat = np.unique(y[:, 0], return_inverse=True)
        labels = as_array(y[:, 1].astype(np.float64), np.uint32, "y[:, 1] (grasp point labels)", 1)
        missing = [c for c in self.classes_ if c not in geometry]
        if missing:
            raise ValueError(f"geometry lacks categories {missing!r}")
        geo = [as_array(geometry[c], np.float64, f"geometry[{c!r}]", 2, finite=True) for c in self.classes_]
        m = _drape.TwoLayer(self._config())
        m.fit(X, cat.astype(np.uint32), labels, geo)
        self._model = m
        self.n_features_in_ = X.shape[1]
        return self

    def predict_group(self, X: Any) -> dict[str, Any]:
        """One grasp from its images' features [m, d]: ``category`` (None = undecided),
        ``label`` (None when undecided), ``vote_share``, ``image_categories``, ``image_labels``."""
        _check_fitted(self, "_model")
        X = _check_X(X)
        _check_n_features(self, X)
        d = self._model.predict_group(X)
        d["category"] = None if d["category"] is None else self.classes_[d["category"]]
        d["image_categories"] = self.classes_[d["image_categories"]]
        return d

    def predict(self, groups: Sequence[Any]) -> np.ndarray:
        """``[n_groups, 2]`` object array of ``(category, label)`` (None, None = undecided)."""
        out = np.empty((len(groups), 2), dtype=object)
        for i, g in enumerate(groups):
            d = self.predict_group(g)
            out[i] = (d["category"], d["label"])
        return out
