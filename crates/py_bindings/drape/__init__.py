"""drape — recognising a hanging garment's category and grasp point from depth images.

Python interface to the Rust pipeline of Li, Chen & Allen, *Recognition of Deformable Object
Category and Pose* (Fig. 2): garment templates → XPBD drape → depth rendering on the 90-camera
dome (+ Kinect sensor model) → MCAP datasets → dense SIFT → sparse codes over a learned codebook
→ spatial pyramid max pooling → two-layer SVM classifier; ``train``/``load_model``/``recognize``
use the model file of ``drape train`` and give ``drape recognize``'s answers. The computation runs in Rust
(``drape._drape``) with the GIL released; this package adds numpy conversions, configuration by
keyword, a lazy ``Dataset`` and scikit-learn-compatible estimators (``drape.estimators``).

Conventions: metres, world z up, the gripper's pinch point (the grasp point) at the origin; depth images are float32
``[h, w]`` (or stacks ``[n, h, w]``), NaN = no return; masks uint8, 255 on the garment;
grasp point labels are 1-based. Bad input raises ``ValueError``/``TypeError``, file problems
``OSError``, damaged files / divergence / GPU failures ``drape.DrapeError``.
"""

from __future__ import annotations

import json
import os
from typing import Any, Iterator, Mapping, Sequence

import numpy as np

# First: the runtime directory must be in place before Mesa is loaded (see _runtime).
from . import _runtime  # noqa: F401
from . import _drape
from ._arrays import as_array as _as
from ._config import config_json, defaults
from ._drape import DrapeError, Garment, Recognizer

__version__: str = _drape.__version__

__all__ = [
    "__version__", "DrapeError", "defaults", "config_json",
    "catalogue", "Garment", "template", "load_garment", "drape",
    "dome", "rotation_capture", "Renderer", "render", "apply_sensor", "crop_to_mask",
    "generate_shard", "generate_dataset", "read_shard", "write_shard", "Dataset",
    "DenseSift", "dense_sift", "depth_to_intensity",
    "encode", "load_codebook", "save_codebook", "spatial_pyramid_pool", "label_pruning",
    "Recognizer", "load_model", "recognize", "train", "synthetic_dataset",
    "SparseCoder", "DictionaryLearner", "SpatialPyramidPooling", "LinearSVC", "SVC",
    "TwoLayerClassifier",
]


def _cfg(stage: str, config: Mapping[str, Any] | None, kwargs: Mapping[str, Any]) -> str:
    return config_json(stage, config, **kwargs)


# --- garments -------------------------------------------------------------------------------


def catalogue() -> list[dict[str, Any]]:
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


def drape(garment: Garment, label: int, config: Mapping[str, Any] | None = None, **kwargs: Any) -> dict[str, Any]:
    """Drapes ``garment`` held at grasp point ``label`` (1-based) until it is at rest.

    Keyword arguments override ``DrapeConfig`` fields (``dt``, ``substeps``, ``max_steps``,
    ``seed``, ...; see ``defaults("drape")``). Returns ``vertices`` float32 ``[n, 3]`` (world
    metres, pinch point at the origin), ``faces``, ``vertex_labels``, ``held``, ``yaw``,
    ``stats``.
    """
    if not isinstance(garment, Garment):
        raise TypeError(f"garment must be a drape.Garment, got {type(garment).__name__}")
    return _drape.drape_garment(garment, int(label), _cfg("drape", config, kwargs))


def dome(target: Sequence[float] = (0.0, 0.0, -0.45), config: Mapping[str, Any] | None = None, **kwargs: Any) -> dict[str, np.ndarray]:
    """Views of the 90-camera dome around ``target`` (dict of ``rotation`` ``[n, 3, 3]``,
    ``translation`` ``[n, 3]``, ``height_group``, ``azimuth_deg``, ``elevation_deg``)."""
    return _drape.dome(_cfg("dome", config, kwargs), [float(t) for t in target])


def rotation_capture(target: Sequence[float] = (0.0, 0.0, -0.45), config: Mapping[str, Any] | None = None, **kwargs: Any) -> dict[str, np.ndarray]:
    """Views of the rotating-garment capture about the vertical axis through ``target``."""
    return _drape.rotation_capture(_cfg("rotation", config, kwargs), [float(t) for t in target])


class Renderer:
    """Depth renderer; keyword arguments override ``RenderConfig`` (``backend`` = ``"Auto"``,
    ``"Wgpu"`` or ``"Reference"``, ``intrinsics``, ``near_m``, ...)."""

    def __init__(self, config: Mapping[str, Any] | None = None, **kwargs: Any) -> None:
        self._r = _drape.Renderer(_cfg("render", config, kwargs))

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


def render(vertices: Any, faces: Any, views: Mapping[str, Any] | None = None, sensor: str | Mapping[str, Any] = "ideal",
           seed: int = 0, config: Mapping[str, Any] | None = None, **kwargs: Any) -> dict[str, np.ndarray]:
    """Renders a garment mesh (object) from ``views`` (default: the dome aimed at the mesh's
    bounding-box centre) and applies the sensor model (``"ideal"``, ``"kinect"`` or a
    ``SensorModel`` dict), frame ``i`` with seed ``seed + i``. Returns ``depth`` float32
    ``[n, h, w]``, ``mask`` uint8 ``[n, h, w]``, the views' ``rotation``, ``translation``,
    ``height_group``, ``azimuth_deg``, ``elevation_deg``."""
    v = _as(vertices, np.float32, "vertices", 2)
    f = _as(faces, np.uint32, "faces", 2)
    r = Renderer(config, **kwargs)
    if views is None:
        if len(v) == 0:
            raise ValueError("vertices is empty")
        views = dome(((v.min(0) + v.max(0)) / 2).astype(float).tolist(), r.config["dome"])
    depth, mask = r.render([(v, f, True)], views)
    sensor_json = sensor if isinstance(sensor, str) else json.dumps(sensor)
    if sensor_json != "ideal":
        depth, mask = apply_sensor(depth, mask, sensor_json, seed=seed, intrinsics=r.config["intrinsics"])
    out = dict(views)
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
    intr = dict(defaults("intrinsics"))
    if intrinsics:
        intr.update(intrinsics)
    else:
        intr.update(width=d.shape[-1], height=d.shape[-2])
    return _drape.apply_sensor(d, m, s, json.dumps(intr), int(seed))


def crop_to_mask(depth: Any, mask: Any, margin: int = 8) -> tuple[np.ndarray, np.ndarray, int, int] | None:
    """Crops a frame to its mask's bounding box plus ``margin`` pixels: ``(depth, mask, x0,
    y0)``, or None for an empty mask."""
    return _drape.crop_to_mask(_as(depth, np.float32, "depth", 2), _as(mask, np.uint8, "mask", 2), int(margin))


def generate_shard(garment: Garment, label: int, config: Mapping[str, Any] | None = None,
                   render: Mapping[str, Any] | None = None, **kwargs: Any) -> dict[str, Any]:
    """One shard exactly as ``drape generate`` makes it (drape, render with the gripper,
    sensor noise with the per-view seeds). ``kwargs`` override ``GenerateConfig`` fields."""
    return _drape.generate_shard(garment, int(label), _cfg("generate", config, kwargs), config_json("render", render))


def generate_dataset(out_dir: str | os.PathLike[str], config: Mapping[str, Any] | None = None,
                     render: Mapping[str, Any] | None = None, force: bool = False, jobs: int = 0,
                     **kwargs: Any) -> dict[str, Any]:
    """Generates (or resumes) a dataset directory as ``drape generate`` does."""
    return _drape.generate_dataset(os.fspath(out_dir), _cfg("generate", config, kwargs),
                                   config_json("render", render), bool(force), int(jobs))


# --- datasets -------------------------------------------------------------------------------


def read_shard(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Reads one MCAP shard: ``meta``, ``depth`` ``[n, h, w]``, ``mask``, ``position``,
    ``orientation`` (x, y, z, w), ``height_group``, ``azimuth_deg``, ``intrinsics``,
    ``mesh_ply``."""
    return _drape.read_shard(os.fspath(path))


def write_shard(path: str | os.PathLike[str], meta: Mapping[str, Any], depth: Any, mask: Any, position: Any,
                orientation: Any, height_group: Any, azimuth_deg: Any, intrinsics: Mapping[str, Any],
                mesh_ply: bytes | None = None) -> None:
    """Writes one shard atomically (the layout ``read_shard`` returns)."""
    m = dict(meta)
    for k in ("material", "drape_stats"):
        if not isinstance(m.get(k, ""), str):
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
            self.manifest: dict[str, Any] | None = None
        else:
            self.manifest = _drape.read_manifest(self.path)
            self._files = [os.path.join(self.path, s["file"]) for s in self.manifest["shards"]]

    @property
    def shards(self) -> list[dict[str, Any]]:
        """The manifest's shard entries (file, garment, category, label, views)."""
        return list(self.manifest["shards"]) if self.manifest else [{"file": os.path.basename(self.path)}]

    def __len__(self) -> int:
        return len(self._files)

    def __getitem__(self, i: int) -> dict[str, Any]:
        return read_shard(self._files[i])

    def __iter__(self) -> Iterator[dict[str, Any]]:
        for f in self._files:
            yield read_shard(f)

    def __repr__(self) -> str:
        return f"Dataset({self.path!r}, shards={len(self)})"


# --- features -------------------------------------------------------------------------------


class DenseSift:
    """Dense SIFT (VLFeat ``vl_dsift`` semantics, bit-for-bit the Rust ``features`` crate).

    Keyword arguments override ``DsiftConfig`` (``bin_size``, ``step``, ``fast``,
    ``window_size``, ``bounds``, ``smoothing_sigma``, ``multiscale``, ``depth_mapping``,
    ``min_coverage``). Images are float32 ``[h, w]`` (other dtypes are converted). Methods
    return ``(frames [n, 3] = (x, y, norm), descriptors [n, 128], sizes [n])``.
    """

    def __init__(self, config: Mapping[str, Any] | None = None, **kwargs: Any) -> None:
        self._s = _drape.DenseSift(_cfg("dsift", config, kwargs))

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


def dense_sift(image: Any, **kwargs: Any) -> tuple[np.ndarray, np.ndarray]:
    """``(frames, descriptors)`` of dense SIFT on ``image`` (see :class:`DenseSift`)."""
    frames, desc, _ = DenseSift(**kwargs).extract(image)
    return frames, desc


def depth_to_intensity(depth: Any, mask: Any, mapping: str | Mapping[str, Any] = "MinMax") -> np.ndarray:
    """Depth crop → intensity in [0, 1] (near = bright) with a ``DepthMapping``."""
    return _drape.depth_to_intensity(_as(depth, np.float32, "depth", 2), _as(mask, np.uint8, "mask", 2), json.dumps(mapping))


# --- sparse codes and pooling ----------------------------------------------------------------


def encode(dictionary: Any, x: Any, config: Mapping[str, Any] | None = None, dense: bool = True, **kwargs: Any) -> Any:
    """Lasso codes of the rows of ``x`` over ``dictionary`` (``[k, d]``, unit-norm rows):
    ``argmin_w ½‖x − Dᵀw‖² + λ‖w‖₁`` (``lambda`` = scikit-learn's ``alpha``). Returns a dense
    float32 ``[n, k]`` array, or with ``dense=False`` a ``scipy.sparse.csr_matrix``."""
    D = _as(dictionary, np.float32, "dictionary", 2, finite=True)
    X = _as(x, np.float32, "x", 2, finite=True)
    indptr, indices, values, _gap = _drape.encode(D, X, _cfg("lasso", config, kwargs))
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


def load_model(path: str | os.PathLike[str]) -> Recognizer:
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


def recognize(model: Recognizer | str | os.PathLike[str], depth: Any, mask: Any = None) -> dict[str, Any]:
    """Garment category, grasp point label and vote share of one grasp, exactly as
    ``drape recognize --model MODEL INPUT --json`` computes them.

    ``model`` is a :class:`Recognizer` (see :func:`load_model`) or the path of a model file
    written by ``drape train``. ``depth`` is one frame ``[h, w]`` or the frames of one grasp
    ``[n, h, w]``, voted together as the CLI votes the frames of one INPUT: float metres or
    ``uint16`` millimetres; zero, negative and NaN values are "no return". ``mask`` (uint8,
    255 on the garment, same shape) is optional: without it each frame is segmented as the
    nearest connected object, as the CLI does.

    Returns the CLI's JSON object as a dict: ``category`` (name; None = the vote is below the
    model's threshold — regrasp), ``garment``, ``vote_share``, ``label`` (1-based grasp point
    label), ``flat_xyz`` (its flat-garment coordinates, metres), ``frames``, ``frames_used``,
    ``frame_categories``, ``frame_labels``. Frames without a garment are skipped; a grasp with
    none raises ``ValueError``.
    """
    if not isinstance(model, Recognizer):
        model = load_model(model)
    d = _depth_frames(depth)
    m = None if mask is None else _as(mask, np.uint8, "mask", (2, 3))
    return model.recognize(d, m)


def train(data: str | os.PathLike[str], out: str | os.PathLike[str] | None = None,
          config: Mapping[str, Any] | None = None, small: bool = False, **kwargs: Any) -> Recognizer:
    """Trains the two-layer model on a dataset directory exactly as ``drape train`` does (the
    same code, the same model for the same dataset, configuration and seed; ``small`` is
    ``--small``, ``config``/``kwargs`` override ``PipelineConfig`` fields as ``--config`` does,
    e.g. ``seed=3`` or ``dict={"n_atoms": 32}``). Writes the model file to ``out`` when given.
    The dataset needs two garment categories and two grasp point labels per garment."""
    cfg = config_json("pipeline_small" if small else "pipeline", config, **kwargs)
    return _drape.train(os.fspath(data), cfg, None if out is None else os.fspath(out))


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


from .estimators import (  # noqa: E402  (the estimators use the helpers above)
    DictionaryLearner,
    LinearSVC,
    SparseCoder,
    SpatialPyramidPooling,
    SVC,
    TwoLayerClassifier,
)
