"""drape — recognising a hanging garment's category and grasp point from depth images.

Python interface to the Rust pipeline of Li, Chen & Allen, *Recognition of Deformable Object
Category and Pose* (Fig. 2): garment templates → XPBD drape → depth rendering on the 90-camera
dome (+ Kinect sensor model) → MCAP datasets → dense SIFT → sparse codes over a learned codebook
→ spatial pyramid max pooling → two-layer SVM classifier; ``train``/``load_model``/``recognize``
use the model file of ``drape train`` and give ``drape recognize``'s answers. The computation runs in Rust
(``drape._drape``) with the GIL released; this package adds numpy conversions, configuration by
keyword, a lazy ``Dataset`` and scikit-learn-compatible estimators (``drape.estimators``, which
need scikit-learn: ``pip install drape[sklearn]``).

Configuration is by keyword argument in snake_case, enum values as lower-case strings
(``backend="reference"``, ``depth_mapping="minmax"``) or one-key mappings
(``{"median_centred": {"range_m": 0.3}}``); a ``config`` mapping of the same spelling sets the
rarer fields (``defaults(stage)`` lists them all). Results are ``TypedDict``s (``drape.types``).

Conventions: metres, world z up, the gripper's pinch point (the grasp point) at the origin; depth images are float32
``[h, w]`` (or stacks ``[n, h, w]``), NaN = no return; masks uint8, 255 on the garment;
grasp point labels are 1-based. Bad input raises ``ValueError``/``TypeError``, file problems
``OSError``, damaged files / divergence / GPU failures ``drape.DrapeError``.
"""

from __future__ import annotations

import json
import os
from typing import TYPE_CHECKING, Any, Iterable, Iterator, Mapping, Optional, Sequence, Union, cast

import numpy as np

# First: the runtime directory must be in place before Mesa is loaded (see _runtime).
from . import _runtime  # noqa: F401
from . import _drape
from ._arrays import as_array as _as
from . import _types, types
from ._config import config_json as _config_json
from ._config import defaults
from ._drape import DrapeError, Garment, Recognizer
from ._types import DrapeResult, Fig7Curve, GenerateReport, Recognition, Shard, Views

if TYPE_CHECKING:
    from .estimators import (
        SVC,
        DictionaryLearner,
        LinearSVC,
        SparseCoder,
        SpatialPyramidPooling,
        TwoLayerClassifier,
    )

__version__: str = _drape.__version__

__all__ = [
    "__version__", "DrapeError", "defaults", "config_json",
    "catalogue", "Garment", "template", "load_garment", "drape",
    "dome", "rotation_capture", "Renderer", "render", "apply_sensor", "crop_to_mask",
    "generate_shard", "generate_dataset", "read_shard", "write_shard", "Dataset",
    "DenseSift", "dense_sift", "depth_to_intensity",
    "encode", "load_codebook", "save_codebook", "spatial_pyramid_pool", "label_pruning",
    "Recognizer", "load_model", "recognize", "recognize_stream", "train", "synthetic_dataset", "demo", "preview", "fig7_curve",
    "types", "SparseCoder", "DictionaryLearner", "SpatialPyramidPooling", "LinearSVC", "SVC",
    "TwoLayerClassifier",
]


_ESTIMATORS = ("SparseCoder", "DictionaryLearner", "SpatialPyramidPooling", "LinearSVC", "SVC", "TwoLayerClassifier")


def __getattr__(name: str) -> Any:
    # The estimators import scikit-learn; load them on first use so `import drape` needs only numpy.
    if name in _ESTIMATORS:
        try:
            from . import estimators
        except ImportError as e:
            raise ImportError(f"drape.{name} needs scikit-learn: pip install 'drape[sklearn]' ({e})") from e
        return getattr(estimators, name)
    raise AttributeError(f"module 'drape' has no attribute {name!r}")


def _cfg(stage: str, config: Optional[Mapping[str, Any]], **fields: Any) -> str:
    return _config_json(stage, config, **fields)


def config_json(stage: str, config: Optional[Mapping[str, Any]] = None) -> str:
    """The JSON text of ``stage``'s configuration (see :func:`defaults`) with ``config`` (Python
    spelling) applied, as the Rust stage reads it (e.g. ``drape train --config``)."""
    return _config_json(stage, config)


# --- garments -------------------------------------------------------------------------------


def catalogue() -> list[_types.CatalogueEntry]:
    """The built-in garment templates (name, category, label count, openings, sizes, the
    paper's largest label distance in cm)."""
    return _drape.catalogue()


def template(name: str, size: str = "M", edge_length: float = 0.015, layer_gap: float = 0.005) -> Garment:
    """The built-in garment ``name`` (see :func:`catalogue`); an unknown name raises ValueError."""
    return Garment.template(name, size, edge_length, layer_gap)


def load_garment(obj: str | os.PathLike[str], labels: str | os.PathLike[str]) -> Garment:
    """A user garment from an OBJ mesh and its labels JSON file."""
    return Garment.load(os.fspath(obj), os.fspath(labels))


# --- simulation and rendering ---------------------------------------------------------------


def drape(garment: Garment, label: int, config: Optional[Mapping[str, Any]] = None, *,
          dt: Optional[float] = None, substeps: Optional[int] = None, max_steps: Optional[int] = None,
          seed: Optional[int] = None, self_collision: Optional[bool] = None, gripper_collision: Optional[bool] = None,
          tethers: Optional[bool] = None, thickness: Optional[float] = None, gravity: Optional[float] = None,
          jitter: Optional[float] = None) -> DrapeResult:
    """Drapes ``garment`` held at grasp point ``label`` (1-based) until it is at rest.

    The keywords set the XPBD drape's time step (s), substeps per step, step budget, seed,
    collisions, tethers, cloth thickness (m), gravity (m/s²) and initial jitter; None keeps the
    default (``defaults("drape")``, which also lists the rarer fields ``config`` can set).
    Returns ``vertices`` float32 ``[n, 3]`` (world metres, pinch point at the origin),
    ``faces``, ``vertex_labels``, ``held``, ``label``, ``yaw``, ``stats``.
    """
    if not isinstance(garment, Garment):
        raise TypeError(f"garment must be a drape.Garment, got {type(garment).__name__}")
    cfg = _cfg("drape", config, dt=dt, substeps=substeps, max_steps=max_steps, seed=seed,
               self_collision=self_collision, gripper_collision=gripper_collision, tethers=tethers,
               thickness=thickness, gravity=gravity, jitter=jitter)
    return _drape.drape_garment(garment, int(label), cfg)


def dome(target: Sequence[float] = (0.0, 0.0, -0.45), config: Optional[Mapping[str, Any]] = None, *,
         radius_m: Optional[float] = None, ring_elevations_deg: Optional[Sequence[float]] = None,
         ring_cameras: Optional[Sequence[int]] = None, azimuth_offset_deg: Optional[float] = None) -> Views:
    """Views of the camera dome around ``target`` (the paper's 90 cameras on five rings at
    1.5 m by default; None keeps a default)."""
    cfg = _cfg("dome", config, radius_m=radius_m, ring_elevations_deg=_list(ring_elevations_deg, float),
               ring_cameras=_list(ring_cameras, int), azimuth_offset_deg=azimuth_offset_deg)
    return _drape.dome(cfg, [float(t) for t in target])


def _list(v: Optional[Sequence[Any]], kind: Any) -> Optional[list[Any]]:
    return None if v is None else [kind(x) for x in v]


def rotation_capture(target: Sequence[float] = (0.0, 0.0, -0.45), config: Optional[Mapping[str, Any]] = None, *,
                     radius_m: Optional[float] = None, height_m: Optional[float] = None,
                     views_per_turn: Optional[int] = None, turns: Optional[int] = None,
                     start_azimuth_deg: Optional[float] = None) -> Views:
    """Views of the rotating-garment capture about the vertical axis through ``target``
    (None keeps a default)."""
    cfg = _cfg("rotation", config, radius_m=radius_m, height_m=height_m, views_per_turn=views_per_turn,
               turns=turns, start_azimuth_deg=start_azimuth_deg)
    return _drape.rotation_capture(cfg, [float(t) for t in target])


class Renderer:
    """Depth renderer: ``backend`` ``"auto"`` (the GPU when there is one, else the reference
    rasterizer), ``"wgpu"`` or ``"reference"``; ``intrinsics`` (``width``, ``height``, ``fx``,
    ``fy``, ``cx``, ``cy``; any subset), ``near_m``, ``views_per_submission``; None keeps a
    default (``defaults("render")``)."""

    def __init__(self, config: Optional[Mapping[str, Any]] = None, *, backend: Optional[str] = None,
                 intrinsics: Optional[Mapping[str, Any]] = None, near_m: Optional[float] = None,
                 views_per_submission: Optional[int] = None) -> None:
        self._r = _drape.Renderer(_cfg("render", config, backend=backend, intrinsics=intrinsics, near_m=near_m,
                                       views_per_submission=views_per_submission))

    @property
    def description(self) -> str:
        """The backend in use."""
        return self._r.description

    @property
    def config(self) -> dict[str, Any]:
        """The renderer's configuration."""
        return self._r.config

    def render(self, meshes: Sequence[tuple[Any, Any, bool]], views: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
        """Renders ``(depth float32 [n, h, w], mask uint8 [n, h, w])`` of the scene ``meshes``
        (``(vertices, faces, is_object)`` tuples) from every view."""
        ms = [(_as(v, np.float32, "vertices", 2), _as(f, np.uint32, "faces", 2), bool(o)) for v, f, o in meshes]
        vs = {
            "rotation": _as(views["rotation"], np.float64, "views['rotation']", 3),
            "translation": _as(views["translation"], np.float64, "views['translation']", 2),
        }
        for k, dt in (("height_group", np.uint8), ("azimuth_deg", np.float64), ("elevation_deg", np.float64)):
            if k in views:
                vs[k] = _as(views[k], dt, f"views[{k!r}]", 1)
        return self._r.render(ms, vs)


def render(vertices: Any, faces: Any, views: Optional[Mapping[str, Any]] = None,
           sensor: Union[str, Mapping[str, Any]] = "ideal", seed: int = 0, config: Optional[Mapping[str, Any]] = None, *,
           backend: Optional[str] = None, intrinsics: Optional[Mapping[str, Any]] = None) -> dict[str, np.ndarray]:
    """Renders a garment mesh (object) from ``views`` (default: the dome aimed at the mesh's
    bounding-box centre) and applies the sensor model (``"ideal"``, ``"kinect"`` or a
    ``SensorModel`` dict), frame ``i`` with seed ``seed + i``. Returns ``depth`` float32
    ``[n, h, w]``, ``mask`` uint8 ``[n, h, w]``, the views' ``rotation``, ``translation``,
    ``height_group``, ``azimuth_deg``, ``elevation_deg``."""
    v = _as(vertices, np.float32, "vertices", 2)
    f = _as(faces, np.uint32, "faces", 2)
    r = Renderer(config, backend=backend, intrinsics=intrinsics)
    if views is None:
        if len(v) == 0:
            raise ValueError("vertices is empty")
        views = dome(((v.min(0) + v.max(0)) / 2).astype(float).tolist(), r.config["dome"])
    depth, mask = r.render([(v, f, True)], views)
    sensor_json = sensor if isinstance(sensor, str) else json.dumps(sensor)
    if sensor_json != "ideal":
        depth, mask = apply_sensor(depth, mask, sensor_json, seed=seed, intrinsics=r.config["intrinsics"])
    out = cast("dict[str, np.ndarray]", dict(views))
    out.update(depth=depth, mask=mask)
    return out


def apply_sensor(depth: Any, mask: Any, sensor: str | Mapping[str, Any] = "kinect", seed: int = 0,
                 intrinsics: Mapping[str, Any] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The Kinect v1 sensor model (or ``"ideal"``, or a ``SensorModel`` dict) applied to depth
    frames ``[h, w]`` / ``[n, h, w]`` with their masks; frame ``i`` uses seed ``seed + i``.
    Returns new ``(depth, mask)`` arrays."""
    d = _as(depth, np.float32, "depth", (2, 3))
    m = _as(mask, np.uint8, "mask", (2, 3))
    s = sensor if isinstance(sensor, str) else json.dumps(sensor)
    intr: dict[str, Any] = dict(defaults("intrinsics"))
    if intrinsics:
        intr.update(intrinsics)
    else:
        intr.update(width=d.shape[-1], height=d.shape[-2])
    return _drape.apply_sensor(d, m, s, json.dumps(intr), int(seed))


def crop_to_mask(depth: Any, mask: Any, margin: int = 8) -> tuple[np.ndarray, np.ndarray, int, int] | None:
    """Crops a frame to its mask's bounding box plus ``margin`` pixels: ``(depth, mask, x0,
    y0)``, or None for an empty mask."""
    return _drape.crop_to_mask(_as(depth, np.float32, "depth", 2), _as(mask, np.uint8, "mask", 2), int(margin))


def _generate_cfg(config: Optional[Mapping[str, Any]], **fields: Any) -> str:
    return _cfg("generate", config, **fields)


def generate_shard(garment: Garment, label: int, config: Optional[Mapping[str, Any]] = None,
                   render: Optional[Mapping[str, Any]] = None, *, views: Union[str, Mapping[str, int], None] = None,
                   sensor: Optional[str] = None, seed: Optional[int] = None,
                   intrinsics: Optional[Mapping[str, Any]] = None, drape: Optional[Mapping[str, Any]] = None,
                   perturb_material: Optional[float] = None) -> Shard:
    """One shard exactly as ``drape generate`` makes it (drape, render with the gripper,
    sensor noise with the per-view seeds): ``views`` ``"dome"``, ``{"rotate": n}`` or
    ``{"random": n}``; ``sensor`` ``"ideal"`` or ``"kinect"``; ``drape`` the drape's settings
    (as :func:`drape`'s keywords); ``render`` the renderer's (as :class:`Renderer`'s). None keeps
    a default (``defaults("generate")``)."""
    cfg = _generate_cfg(config, views=views, sensor=sensor, seed=seed, intrinsics=intrinsics, drape=drape,
                        perturb_material=perturb_material)
    return _drape.generate_shard(garment, int(label), cfg, _config_json("render", render))


def generate_dataset(out_dir: Union[str, os.PathLike[str]], config: Optional[Mapping[str, Any]] = None,
                     render: Optional[Mapping[str, Any]] = None, force: bool = False, jobs: int = 0, *,
                     garments: Optional[Sequence[str]] = None, labels: Optional[Sequence[int]] = None,
                     size: Optional[str] = None, edge_length: Optional[float] = None,
                     views: Union[str, Mapping[str, int], None] = None, sensor: Optional[str] = None,
                     seed: Optional[int] = None, intrinsics: Optional[Mapping[str, Any]] = None,
                     drape: Optional[Mapping[str, Any]] = None) -> GenerateReport:
    """Generates (or resumes) a dataset directory as ``drape generate`` does: one shard per
    garment and label (``labels`` None = all of each garment's); the other keywords as
    :func:`generate_shard`'s. ``jobs`` = shards in parallel (0 = all cores)."""
    cfg = _generate_cfg(config, garments=_list(garments, str), labels=_list(labels, int), size=size,
                        edge_length=edge_length, views=views, sensor=sensor, seed=seed, intrinsics=intrinsics,
                        drape=drape)
    return _drape.generate_dataset(os.fspath(out_dir), cfg, _config_json("render", render), bool(force), int(jobs))


# --- datasets -------------------------------------------------------------------------------


def read_shard(path: Union[str, os.PathLike[str]]) -> Shard:
    """Reads one MCAP shard: ``meta``, ``depth`` ``[n, h, w]``, ``mask``, ``position``,
    ``orientation`` (x, y, z, w), ``height_group``, ``azimuth_deg``, ``intrinsics``,
    ``mesh_ply``."""
    return _drape.read_shard(os.fspath(path))


def write_shard(path: str | os.PathLike[str], meta: Mapping[str, Any], depth: Any, mask: Any, position: Any,
                orientation: Any, height_group: Any, azimuth_deg: Any, intrinsics: Mapping[str, Any],
                mesh_ply: bytes | None = None) -> None:
    """Writes one shard atomically (the layout ``read_shard`` returns)."""
    m = dict(meta)
    for k in ("material", "drape_stats", "grasp"):
        if k in m and not isinstance(m[k], str):
            m[k] = json.dumps(m[k])
    m["seed"] = int(m.get("seed", 0))
    m["label"] = int(m["label"])
    _drape.write_shard(
        os.fspath(path), json.dumps(m), _as(depth, np.float32, "depth", 3), _as(mask, np.uint8, "mask", 3),
        _as(position, np.float64, "position", 2), _as(orientation, np.float64, "orientation", 2),
        _as(height_group, np.uint8, "height_group", 1), _as(azimuth_deg, np.float64, "azimuth_deg", 1),
        json.dumps(dict(intrinsics)), mesh_ply)


class Dataset:
    """A dataset directory (``manifest.json`` + MCAP shards), read lazily: ``len(ds)`` shards,
    ``ds[i]`` reads shard ``i`` (see :func:`read_shard`), iteration streams them one at a
    time."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = os.fspath(path)
        if os.path.isfile(self.path):
            self._files = [self.path]
            self.manifest: Optional[_types.Manifest] = None
        else:
            self.manifest = _drape.read_manifest(self.path)
            self._files = [os.path.join(self.path, s["file"]) for s in self.manifest["shards"]]

    @property
    def shards(self) -> list[_types.ManifestShard]:
        """The manifest's shard entries (file, garment, category, label, views); a lone shard
        file has no manifest, so its entry has only ``file``."""
        if self.manifest:
            return list(self.manifest["shards"])
        return [{"file": os.path.basename(self.path)}]  # type: ignore[typeddict-item]

    def __len__(self) -> int:
        return len(self._files)

    def __getitem__(self, i: int) -> Shard:
        return read_shard(self._files[i])

    def __iter__(self) -> Iterator[Shard]:
        for f in self._files:
            yield read_shard(f)

    def __repr__(self) -> str:
        return f"Dataset({self.path!r}, shards={len(self)})"


# --- features -------------------------------------------------------------------------------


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


# --- sparse codes and pooling ----------------------------------------------------------------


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


# --- recognition: the model file of `drape train` -----------------------------------------


def load_model(path: Union[str, os.PathLike[str]]) -> Recognizer:
    """The model file written by ``drape train`` (or :func:`train`, ``Recognizer.save``),
    ready for recognition. A missing file raises ``FileNotFoundError``; a damaged file, or one
    written by another drape version, ``DrapeError``."""
    return Recognizer.load(os.fspath(path))


def _depth_frames(depth: Any) -> np.ndarray:
    """``depth`` in metres as float32, with the units of ``drape recognize``'s readers: float
    arrays are metres, ``uint16`` arrays millimetres (0 = no return)."""
    a = depth if isinstance(depth, np.ndarray) else np.asarray(depth)
    if a.dtype == np.uint16:
        a = a.astype(np.float32) / np.float32(1000.0)
    return _as(a, np.float32, "depth", (2, 3))


def recognize(
    model: Union[Recognizer, str, os.PathLike[str]],
    depth: Any,
    mask: Any = None,
    intrinsics: Union[Sequence[float], str, os.PathLike[str], None] = None,
    gripper_xyz: Optional[Sequence[float]] = None,
) -> Recognition:
    """Garment category, grasp point label and vote share of one grasp, exactly as
    ``drape recognize --model MODEL INPUT --json`` computes them.

    ``model`` is a :class:`Recognizer` (see :func:`load_model`) or the path of a model file
    written by ``drape train``. ``depth`` is one frame ``[h, w]`` or the frames of one grasp
    ``[n, h, w]``, voted together as the CLI votes the frames of one INPUT: float metres or
    ``uint16`` millimetres; zero, negative and NaN values are "no return". ``mask`` (uint8,
    255 on the garment, same shape) is optional: without it each frame is segmented as the
    CLI does. ``intrinsics`` is the depth camera's ``(fx, fy, cx, cy)`` in pixels or the path
    of a calibration file (a ROS ``camera_calibration`` YAML or CameraInfo-like JSON), as
    ``--intrinsics`` takes; without it a Kinect's are assumed and ``intrinsics_assumed`` says
    so. ``gripper_xyz`` is where the gripper holds the garment in the camera frame (metres),
    as ``--gripper-xyz``: the garment is then what hangs below it.

    Returns the CLI's JSON object as a dict: ``category`` (name; None: see ``reason``),
    ``garment``, ``vote_share``, ``label`` (1-based grasp point label), ``flat_xyz`` (its
    flat-garment coordinates, metres), ``estimate_xyz`` (a point between the labels: Algorithm
    1's mean of the labels it kept), ``frames``, ``frames_used``, ``frame_categories``,
    ``frame_labels``, ``skipped`` (the skipped frames and why), ``reason`` (``"no garment: …"``
    when no frame holds an object, none has a valid depth, or the object is unlike every
    garment training saw — a wall, a box —; ``"undecided: …"`` when the vote is below the
    threshold; None when a category is named), ``intrinsics`` / ``intrinsics_source`` /
    ``intrinsics_assumed``, ``stamp`` and ``grasp_in_camera`` (where the garment is held in
    the camera frame). Frames without an object are skipped.
    """
    if not isinstance(model, Recognizer):
        model = load_model(model)
    d = _depth_frames(depth)
    m = None if mask is None else _as(mask, np.uint8, "mask", (2, 3))
    if intrinsics is not None and not isinstance(intrinsics, (str, os.PathLike)):
        intrinsics = tuple(float(v) for v in intrinsics)
    g = None if gripper_xyz is None else [float(v) for v in gripper_xyz]
    return model.recognize(d, m, intrinsics, g)


def train(data: Union[str, os.PathLike[str]], out: Union[str, os.PathLike[str], None] = None,
          config: Optional[Mapping[str, Any]] = None, small: bool = False, *, seed: Optional[int] = None,
          n_atoms: Optional[int] = None, crop_size_px: Optional[int] = None,
          train_groups: Optional[Sequence[int]] = None) -> Recognizer:
    """Trains the two-layer model on a dataset directory exactly as ``drape train`` does (the
    same code, the same model for the same dataset, configuration and seed). ``small`` is
    ``--small``; ``seed``, ``n_atoms`` (the codebook size), ``crop_size_px`` and ``train_groups``
    (height groups to train on) are the common settings, and ``config`` — the pipeline
    configuration in Python spelling, as ``--config`` reads it (``defaults("pipeline")``) — sets
    any other, e.g. ``{"classifier": {"vote_threshold": 0.5}}``. Writes the model file to ``out``
    when given. The dataset needs two garment categories and two grasp point labels per garment."""
    cfg = _train_cfg(config, small, seed=seed, n_atoms=n_atoms, crop_size_px=crop_size_px,
                     train_groups=train_groups)
    return _drape.train(os.fspath(data), cfg, None if out is None else os.fspath(out))


def _train_cfg(config: Optional[Mapping[str, Any]], small: bool, *, seed: Optional[int],
               n_atoms: Optional[int], crop_size_px: Optional[int],
               train_groups: Optional[Sequence[int]]) -> str:
    """The full pipeline configuration (JSON) that :func:`train`'s arguments give."""
    stage = "pipeline_small" if small else "pipeline"
    cfg = json.loads(_config_json(stage, config, seed=seed, crop_size_px=crop_size_px,
                                 train_groups=_list(train_groups, int)))
    if n_atoms is not None:
        cfg["dict"]["n_atoms"] = int(n_atoms)
        # As `drape train --codebook-size`: layer 1's columns that are the 1×1 level follow k.
        cols = cfg["classifier"].get("layer1_features")
        if isinstance(cols, dict) and "columns" in cols and cols["columns"].get("start") == 0:
            cols["columns"]["len"] = int(n_atoms)
    return json.dumps(cfg)


def demo(out: Union[str, os.PathLike[str]] = "out/demo", labels: int = 6, edge_length: float = 0.02,
         test_views: int = 30, previews: bool = False, synthetic: bool = False, verbose: bool = True) -> dict[str, Any]:
    """``drape demo``: the README's main job at a small scale — training, validation and test
    sets made by drape's generator with the paper-scale protocol (``labels`` grasp point labels
    per garment, ``edge_length`` metre meshes, ``test_views`` views per test capture), a model,
    its score on the validation set and the test report, all in ``out``. ``synthetic`` uses
    stand-in shapes instead of drapes (seconds instead of a minute); ``previews`` writes the
    training shards' contact sheets; ``verbose`` prints what each step did. Returns ``report``
    (the test report's path) and ``seconds``."""
    return _drape.demo(os.fspath(out), int(labels), float(edge_length), int(test_views), bool(previews),
                       bool(synthetic), bool(verbose))


def synthetic_dataset(out: str | os.PathLike[str], garments: Sequence[str] = ("sweater", "jeans", "shorts"),
                      labels: Sequence[int] = (1, 2, 3), views: str = "dome",
                      dome_cameras: Sequence[int] = (2, 2, 4, 2, 2), kinect: bool = False, perturb: float = 0.0,
                      seed: int = 0, width: int = 160) -> str:
    """Writes a small synthetic dataset in the real on-disk format (manifest + one MCAP shard per
    garment and label), as ``drape demo --synthetic`` does: stand-in folded-cloth shapes sized
    by the garment's category and deformed by the label's flat-garment position — not draped
    garments, but seconds instead of minutes, for tests and smoke runs. ``views`` is ``"dome"``
    (``dome_cameras`` per height-group ring) or ``"rotate:N"``; ``kinect`` applies the sensor
    model; ``perturb`` changes each shard's width and length by up to ± that fraction; images
    are ``width × 3/4 width``. Returns the directory."""
    return _drape.synthetic_dataset(os.fspath(out), [str(g) for g in garments], [int(v) for v in labels],
                                    str(views), [int(c) for c in dome_cameras], bool(kinect), float(perturb),
                                    int(seed), int(width))



# --- looking at data and results ------------------------------------------------------------


def preview(shard: Union[str, os.PathLike[str]], tile_width: int = 160) -> np.ndarray:
    """The contact sheet ``drape preview`` writes for a shard file, as a uint8 RGB image
    ``[h, w, 3]``: one tile ``tile_width`` pixels wide per view, depth colour-mapped over the
    garment's range in that view (near = warm), no return black, the gripper grey, each tile
    stamped with its height group (``G1``–``G5``, ``R`` for the rotating capture)."""
    return _drape.preview(os.fspath(shard), int(tile_width))


def fig7_curve(distances_cm: Any, tolerances_cm: Any = None) -> Fig7Curve:
    """Fig. 7's curve as data (``drape eval``'s): for each tolerance (cm), the fraction of the
    grasps whose predicted grasp point lies within it of the true one on the flat garment.
    ``distances_cm`` has one entry per grasp, NaN (or None) for a grasp not recognised (wrong or
    no category), which misses at every tolerance. ``tolerances_cm`` defaults to 101 points from
    0 to the largest distance."""
    d = np.array([np.nan if v is None else v for v in np.asarray(distances_cm, dtype=object).ravel()],
                 dtype=np.float64)
    if tolerances_cm is None:
        top = float(np.nanmax(d)) if np.isfinite(d).any() else 1.0
        tolerances_cm = np.linspace(0.0, top, 101)
    t = _as(tolerances_cm, np.float64, "tolerances_cm", 1, finite=True)
    return Fig7Curve(tolerance_cm=t, fraction=_drape.within_tolerance(d, t))


def recognize_stream(
    model: Union[Recognizer, str, os.PathLike[str]],
    frames: Iterable[Any],
    intrinsics: Union[Sequence[float], str, os.PathLike[str], None] = None,
    gripper_xyz: Optional[Sequence[float]] = None,
) -> Iterator[Recognition]:
    """Answers each depth frame of ``frames`` (an iterable of ``[h, w]`` arrays, e.g. a camera
    callback's queue) on its own as it arrives, as ``drape recognize --each`` does: a robot
    loop. The model is loaded once; the arguments are :func:`recognize`'s. An item may also
    be a pair ``(depth, gripper_xyz)`` for a gripper that moves between frames."""
    if not isinstance(model, Recognizer):
        model = load_model(model)
    for item in frames:
        depth, grip = item if isinstance(item, tuple) else (item, gripper_xyz)
        d = _depth_frames(depth)
        if d.ndim != 2:
            raise ValueError(f"recognize_stream takes one frame [h, w] at a time, got shape {d.shape}")
        yield recognize(model, d, None, intrinsics, grip)
