"""Features: dense SIFT, the depth-to-intensity mapping, sparse codes over a codebook, spatial
pyramid pooling and label pruning."""

from __future__ import annotations

import json
import os
from typing import Any, Mapping, Optional, Sequence, Union

import numpy as np

from . import _drape
from ._arrays import as_array as _as
from ._arrays import as_list as _list
from ._config import config_json as _cfg
from ._config import config_json as _config_json


class DenseSift:
    """Dense SIFT (VLFeat ``vl_dsift`` semantics, bit-for-bit the Rust ``features`` crate).

    ``bin_size`` (pixels), ``step`` (pixels between frames), ``fast`` (flat window, the paper's;
    else Gaussian), ``window_size``, ``bounds`` (``(x0, y0, x1, y1)``), ``smoothing_sigma``,
    ``multiscale`` (``{"sizes": [...], "magnif": m, "contrast_threshold": t}``, ``vl_phow``),
    ``depth_mapping`` (``"minmax"``, ``{"median_centred": {"range_m": r}}`` or
    ``{"fixed_range": {"near_m": a, "far_m": b}}``), ``min_coverage``; None keeps the default
    (``defaults("dsift")``: the paper's bin 4, step 4, fast). Images are float32 ``[h, w]``
    (other dtypes are converted). Methods return ``(frames [n, 3] = (x, y, norm), descriptors
    [n, 128], sizes [n])``.
    """

    def __init__(self, config: Optional[Mapping[str, Any]] = None, *, bin_size: Optional[int] = None,
                 step: Optional[int] = None, fast: Optional[bool] = None, window_size: Optional[float] = None,
                 bounds: Optional[Sequence[int]] = None, smoothing_sigma: Optional[float] = None,
                 multiscale: Optional[Mapping[str, Any]] = None,
                 depth_mapping: Union[str, Mapping[str, Any], None] = None,
                 min_coverage: Optional[float] = None) -> None:
        self._s = _drape.DenseSift(_cfg("dsift", config, bin_size=bin_size, step=step, fast=fast,
                                        window_size=window_size, bounds=_list(bounds, int),
                                        smoothing_sigma=smoothing_sigma, multiscale=multiscale,
                                        depth_mapping=depth_mapping, min_coverage=min_coverage))

    @property
    def config(self) -> dict[str, Any]:
        """The validated configuration."""
        return self._s.config

    def extract(self, image: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Dense SIFT of an intensity image."""
        return self._s.extract(_as(image, np.float32, "image", 2))

    def extract_u8(self, image: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """As :meth:`extract` with uint8 descriptors."""
        return self._s.extract_u8(_as(image, np.float32, "image", 2))

    def extract_on_object(self, image: Any, mask: Any, min_coverage: float = 0.5) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Frames whose support is at least ``min_coverage`` on the mask."""
        return self._s.extract_on_object(_as(image, np.float32, "image", 2), _as(mask, np.uint8, "mask", 2), float(min_coverage))

    def extract_depth(self, depth: Any, mask: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The paper's path from a depth crop (metres) and its mask."""
        return self._s.extract_depth(_as(depth, np.float32, "depth", 2), _as(mask, np.uint8, "mask", 2))

    def extract_batch(self, images: Sequence[Any]) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """:meth:`extract` over many images in parallel."""
        return self._s.extract_batch([_as(im, np.float32, f"images[{i}]", 2) for i, im in enumerate(images)])


def dense_sift(image: Any, *, bin_size: Optional[int] = None, step: Optional[int] = None,
               fast: Optional[bool] = None) -> tuple[np.ndarray, np.ndarray]:
    """``(frames, descriptors)`` of dense SIFT on ``image`` (see :class:`DenseSift`)."""
    frames, desc, _ = DenseSift(bin_size=bin_size, step=step, fast=fast).extract(image)
    return frames, desc


def depth_to_intensity(depth: Any, mask: Any, mapping: Union[str, Mapping[str, Any]] = "minmax") -> np.ndarray:
    """Depth crop → intensity in [0, 1] (near = bright): ``mapping`` ``"minmax"`` (the crop's
    own range), ``{"median_centred": {"range_m": r}}`` or ``{"fixed_range": {"near_m": a,
    "far_m": b}}``."""
    m = json.loads(_config_json("dsift", depth_mapping=mapping))["depth_mapping"]
    return _drape.depth_to_intensity(_as(depth, np.float32, "depth", 2), _as(mask, np.uint8, "mask", 2), json.dumps(m))


def encode(dictionary: Any, x: Any, *, alpha: Optional[float] = None, solver: Optional[str] = None,
           tol: Optional[float] = None, max_iter: Optional[int] = None, positive: Optional[bool] = None,
           batch_size: Optional[int] = None, dense: bool = True) -> Any:
    """Lasso codes of the rows of ``x`` over ``dictionary`` (``[k, d]``, unit-norm rows):
    ``argmin_w ½‖x − Dᵀw‖² + alpha‖w‖₁`` (scikit-learn's ``alpha``; default 0.15), ``solver``
    ``"active_set"`` (exact, default), ``"fista"`` or ``"ista"``, ``positive`` for codes ≥ 0.
    Returns a dense float32 ``[n, k]`` array, or with ``dense=False`` a
    ``scipy.sparse.csr_matrix``."""
    D = _as(dictionary, np.float32, "dictionary", 2, finite=True)
    X = _as(x, np.float32, "x", 2, finite=True)
    cfg = _cfg("lasso", None, alpha=alpha, solver=solver, tol=tol, max_iter=max_iter, non_negative=positive,
               batch_size=batch_size)
    indptr, indices, values, _gap = _drape.encode(D, X, cfg)
    return _csr_out(indptr, indices, values, (X.shape[0], D.shape[0]), dense)


def _csr_out(indptr: np.ndarray, indices: np.ndarray, values: np.ndarray, shape: tuple[int, int], dense: bool) -> Any:
    if dense:
        out = np.zeros(shape, dtype=np.float32)
        rows = np.repeat(np.arange(shape[0]), np.diff(indptr))
        out[rows, indices] = values
        return out
    import scipy.sparse as sp

    return sp.csr_matrix((values, indices.astype(np.int64), indptr), shape=shape)


def load_codebook(path: str | os.PathLike[str]) -> np.ndarray:
    """A codebook file (float32 ``[k, d]``)."""
    return _drape.load_codebook(os.fspath(path))


def save_codebook(path: str | os.PathLike[str], dictionary: Any) -> None:
    """Writes a codebook (unit-norm rows) in drape's versioned format."""
    _drape.save_codebook(os.fspath(path), _as(dictionary, np.float32, "dictionary", 2, finite=True))


def spatial_pyramid_pool(codes: Any, positions: Any, levels: Sequence[int] = (1, 2, 4), normalize: bool = True) -> np.ndarray:
    """Max pooling of ``|codes|`` (``[n, k]`` dense or scipy CSR) at crop positions ``[n, 2]``
    in [0, 1]² over the pyramid levels (paper eq. 4); returns float32 ``[Σ L² · k]``."""
    cfg = json.dumps({"levels": [int(v) for v in levels], "normalize": bool(normalize)})
    p = _as(positions, np.float32, "positions", 2, finite=True)
    if hasattr(codes, "tocsr"):
        c = codes.tocsr()
        return _drape.spatial_pyramid_pool_csr(
            np.ascontiguousarray(c.indptr, dtype=np.int64), np.ascontiguousarray(c.indices, dtype=np.uint32),
            np.ascontiguousarray(c.data, dtype=np.float32), int(c.shape[1]), p, cfg)
    return _drape.spatial_pyramid_pool(_as(codes, np.float32, "codes", 2, finite=True), p, cfg)


def label_pruning(predicted: Any, coords: Any, xi: float = 0.01) -> int:
    """Algorithm 1: one grasp point label (1-based) from the labels predicted for a grasp's
    images, with the label coordinates ``[L, 3]`` of the category's geometry table."""
    return _drape.label_pruning(_as(predicted, np.uint32, "predicted", 1), _as(coords, np.float64, "coords", 2, finite=True), float(xi))
