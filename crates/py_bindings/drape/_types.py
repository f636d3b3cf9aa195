"""The shapes of drape's results: ``TypedDict``s (plain dicts at run time, described to type
checkers) and small dataclasses. Arrays are numpy arrays of the dtype named in the comment."""

from __future__ import annotations

import sys
from dataclasses import dataclass
from typing import Any, List, Optional

import numpy as np
import numpy.typing as npt

if sys.version_info >= (3, 11):
    from typing import NotRequired, TypedDict
else:  # pragma: no cover
    from typing_extensions import NotRequired, TypedDict

__all__ = [
    "CatalogueEntry", "GarmentLabel", "Material", "ShardMeta", "TrainingSummary", "Geometry", "DrapeResult", "Views", "Intrinsics", "Shard", "ManifestShard",
    "Manifest", "GenerateReport", "Recognition", "RegraspTarget", "TargetImage", "ModelGarment", "DatasetFeatures",
    "Fig7Curve",
]

F32 = npt.NDArray[np.float32]
F64 = npt.NDArray[np.float64]
U8 = npt.NDArray[np.uint8]
U32 = npt.NDArray[np.uint32]
I64 = npt.NDArray[np.int64]


class CatalogueEntry(TypedDict):
    """One built-in garment template (``drape.catalogue()``)."""

    name: str
    category: str
    labels: int
    openings: List[str]
    sizes: List[str]
    paper_max_label_distance_cm: Optional[float]


class GarmentLabel(TypedDict):
    """One grasp point label of a garment (``Garment.labels``)."""

    id: int
    vertex: int
    panel: List[Any]  # [panel name, [u, v]]: where the label sits on the flat pattern


class Material(TypedDict):
    """A garment's cloth (``Garment.material``): density (kg/m²), XPBD compliances, damping,
    friction and the strain limit."""

    name: str
    density: float
    stretch_compliance: float
    bend_compliance: float
    damping: float
    friction: float
    strain_limit: float


class ShardMeta(TypedDict):
    """A shard's metadata (``Shard["meta"]``); ``material``, ``drape_stats`` and ``grasp`` parsed.
    ``grasp`` records where the gripper really closed and what was drawn for the drape (the
    grasp vertex and point on the flat garment, the garment's proportions, ...); shards of older
    generators lack it. ``shard_file`` (the file the shard was made as) and ``config_sha256`` (the
    digest of its generation configuration) are what a resumed ``drape generate`` checks a
    finished shard against; older and synthetic shards lack them."""

    garment: str
    category: str
    label: int
    size: str
    material: Any
    sensor: str
    seed: int
    drape_stats: Any
    code_version: str
    grasp: Any
    shard_file: NotRequired[str]
    config_sha256: NotRequired[str]


class TrainingSummary(TypedDict, total=False):
    """What training saw and how long it took (``Recognizer.training``)."""

    dataset: str
    shards: int
    views: int
    views_skipped: int
    codebook_samples: int
    mean_descriptors_per_view: float
    mean_nonzeros_per_code: float
    seconds_sift_sample: float
    seconds_codebook: float
    seconds_features: float
    seconds_svm: float
    seconds_total: float


class Geometry(TypedDict):
    """A garment's geometry table (``Garment.geometry``): label positions on the flat garment
    (float64 ``[L, 3]``, metres) and their pairwise distances (float64 ``[L, L]``, cm)."""

    flat: F64
    euclidean_cm: F64
    geodesic_cm: F64


class DrapeResult(TypedDict):
    """``drape.drape``: the mesh at rest (float32 ``[n, 3]``, world metres, the pinch point at
    the origin), its faces (uint32 ``[m, 3]``), per-vertex labels (uint32), the held vertices,
    the held label, the gripper's yaw (rad) and the solver's statistics."""

    vertices: F32
    faces: U32
    vertex_labels: U32
    held: U32
    label: int
    yaw: float
    stats: dict[str, Any]


class Views(TypedDict):
    """Camera views: ``rotation`` float64 ``[n, 3, 3]`` (world ← camera, columns = camera axes),
    ``translation`` float64 ``[n, 3]``, ``height_group`` uint8 ``[n]`` (1–5 on the dome, 0 for
    the rotation capture), ``azimuth_deg``, ``elevation_deg`` float64 ``[n]``."""

    rotation: F64
    translation: F64
    height_group: U8
    azimuth_deg: F64
    elevation_deg: F64


class Intrinsics(TypedDict):
    """Pinhole intrinsics (pixels)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float


class Shard(TypedDict):
    """One MCAP shard (``read_shard``; ``generate_shard`` adds ``rest_reached``): ``depth``
    float32 ``[n, h, w]`` (metres, NaN = no return), ``mask`` uint8 ``[n, h, w]``, camera
    ``position`` float64 ``[n, 3]`` and ``orientation`` ``[n, 4]`` (x, y, z, w), ``height_group``,
    ``azimuth_deg``, the shared ``intrinsics``, the draped mesh as PLY bytes."""

    meta: ShardMeta
    depth: F32
    mask: U8
    position: F64
    orientation: F64
    height_group: U8
    azimuth_deg: F64
    intrinsics: Intrinsics
    mesh_ply: Optional[bytes]
    rest_reached: NotRequired[bool]


class ManifestShard(TypedDict):
    """A shard's entry in a dataset's manifest."""

    file: str
    garment: str
    category: str
    label: int
    views: int


class Manifest(TypedDict, total=False):
    """A dataset directory's ``manifest.json``."""

    format: int
    code_version: str
    config: dict[str, Any]
    shards: List[ManifestShard]
    complete: bool


class GenerateReport(TypedDict):
    """``generate_dataset``: the number of shards written and of those kept from an earlier run,
    and the files of the shards whose drape ended on the step budget rather than at rest."""

    written: int
    skipped: int
    not_at_rest: List[str]


class PointHypothesis(TypedDict):
    """One point of the garment a grasp point answer names: flat-garment coordinates (metres,
    the model garment's frame), its vertex on that mesh, and the share of views naming it."""

    flat_xyz: List[float]
    vertex: int
    share: float


class PointEstimate(TypedDict):
    """The grasp point estimator's answer: a point of the whole garment in the frame of
    ``drape garments --export`` at the model's size and edge length (``Recognition.point_frame``),
    folded into the quarter x ≥ 0 on the front layer; its ``vertex`` on that mesh, ``layer``
    (front, back, seam, single), sewing-pattern ``panel``, ``radius_cm`` (held 90 % of the
    validation errors; None until ``drape select`` calibrated it), ``hypotheses`` (the answer
    first, then alternatives) and the sites Algorithm 1 kept."""

    flat_xyz: List[float]
    vertex: int
    layer: str
    panel: Optional[str]
    radius_cm: Optional[float]
    hypotheses: List[PointHypothesis]
    kept_sites: List[int]


class CameraIntrinsics(TypedDict):
    """A frame's pinhole intrinsics, pixels (``Recognition.intrinsics``)."""

    fx: float
    fy: float
    cx: float
    cy: float


class Stamp(TypedDict):
    """The input message's ``std_msgs/Header``: ``frame_id`` and ``stamp_ns`` (since the epoch)."""

    frame_id: str
    stamp_ns: int


class Located(TypedDict):
    """A point of the observed frame: ``pixel`` (u, v), ``camera_xyz`` (metres, the optical
    frame), the input message's ``frame_id`` and ``stamp_ns``, the ``method`` that found it, and
    the point in the TF ``target_frame`` asked for (``target_xyz``, metres)."""

    pixel: List[float]
    camera_xyz: List[float]
    frame_id: Optional[str]
    stamp_ns: Optional[int]
    method: str
    target_frame: Optional[str]
    target_xyz: Optional[List[float]]


class TargetImage(TypedDict):
    """One symmetric image of a regrasp target: its ``flat_xyz`` (model's flat garment,
    metres), ``pixel``, ``predicted_xyz`` (where the registered shape puts it, camera frame)
    and whether it is ``visible`` (on the observed surface)."""

    flat_xyz: List[float]
    pixel: Optional[List[float]]
    predicted_xyz: List[float]
    visible: bool


class RegraspTarget(TypedDict):
    """A regrasp target located in the frame: ``target`` (what was asked, in words), the chosen
    image's ``flat_xyz`` and ``located`` point (pixel, camera frame, TF target frame), whether
    it is ``visible`` (else hidden behind the garment: the predicted point), every symmetric
    image (``images``), the registration (``yaw_deg``, ``mirrored``, ``scale``, ``fit_cm``) and
    the training shard whose hanging shape was registered (``shape``)."""

    target: str
    flat_xyz: List[float]
    located: Located
    visible: bool
    images: List[TargetImage]
    yaw_deg: float
    mirrored: bool
    scale: float
    fit_cm: float
    shape: str


class Recognition(TypedDict):
    """The answer of ``drape recognize --json`` for one grasp, key for key: ``category`` (None:
    see ``reason``), ``garment``, ``vote_share``, ``label`` (1-based grasp point label),
    ``flat_xyz`` (its flat-garment coordinates, metres), ``estimate_xyz`` (a grasp point between
    the labels: Algorithm 1's mean of the labels it kept, metres), ``kept_labels`` (those labels),
    ``point`` (the grasp point estimator's point of the whole garment, a ``PointEstimate``),
    ``point_nearest_label`` and ``point_nearest_label_xyz`` (the label nearest it),
    ``point_frame`` (the frame of every coordinate, in words), ``frames``, ``frames_used`` (frames with
    an object), ``frame_categories``, ``frame_labels``, ``skipped`` (each skipped frame's source
    and why), ``reason`` (why no category is named:
    ``"no garment: …"`` — no object, or one unlike every garment training saw — or
    ``"undecided: …"`` — the vote is below the model's threshold, regrasp; None otherwise),
    ``intrinsics`` (the first frame's, pixels), ``intrinsics_source`` (where they came from),
    ``intrinsics_assumed`` (a frame had none: a Kinect's were assumed), ``stamp`` (the input
    message's header), ``grasp_in_camera`` (where the garment is held, camera frame),
    ``regrasp`` (the regrasp target asked for, a ``RegraspTarget``) and
    ``regrasp_unavailable`` (why it could not be located)."""

    category: Optional[str]
    garment: Optional[str]
    vote_share: float
    label: Optional[int]
    flat_xyz: Optional[List[float]]
    estimate_xyz: Optional[List[float]]
    kept_labels: List[int]
    point: Optional[PointEstimate]
    point_nearest_label: Optional[int]
    point_nearest_label_xyz: Optional[List[float]]
    point_frame: Optional[str]
    frames: int
    frames_used: int
    frame_categories: List[str]
    frame_labels: List[int]
    skipped: List[str]
    reason: Optional[str]
    intrinsics: Optional[CameraIntrinsics]
    intrinsics_source: str
    intrinsics_assumed: bool
    stamp: Optional[Stamp]
    grasp_in_camera: Optional[Located]
    regrasp: Optional[RegraspTarget]
    regrasp_unavailable: Optional[str]


class ModelGarment(TypedDict):
    """A garment a model knows (``Recognizer.garments``): flat-garment label coordinates float64
    ``[labels, 3]`` and their distances float64 ``[labels, labels]`` (cm)."""

    name: str
    category: str
    labels: int
    flat: F64
    euclidean_cm: F64


class DatasetFeatures(TypedDict):
    """``Recognizer.dataset_features``: pooled features float32 ``[n, n_features]`` of every
    usable view, its category id (uint32, index into ``garments``), label (uint32, 1-based),
    height group (uint8), shard index (int64), and the number of views skipped."""

    x: F32
    category: U32
    label: U32
    height_group: U8
    shard: I64
    skipped: int


@dataclass(frozen=True)
class Fig7Curve:
    """Fig. 7's curve: ``fraction[i]`` of the grasps recognised within ``tolerance_cm[i]``."""

    tolerance_cm: F64
    fraction: F64
