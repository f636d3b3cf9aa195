"""Recognition with the model file of ``drape train``: loading, recognising frames and streams,
training, the demo, and looking at data and results."""

from __future__ import annotations

import json
import os
from typing import Any, Iterable, Iterator, Mapping, Optional, Sequence, Union

import numpy as np

from . import _drape
from ._arrays import as_array as _as
from ._arrays import as_list as _list
from ._config import config_json as _config_json
from ._drape import DEMO_EDGE_LENGTH, Recognizer
from ._types import Fig7Curve, Recognition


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
    regrasp: Optional[str] = None,
    hold_from_frame: bool = False,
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
    as ``--gripper-xyz``: the garment is then what hangs below it. ``regrasp`` is a regrasp
    target to locate, as ``--regrasp`` takes it: ``"label:N"`` or ``"X,Y[,front|back]"``
    (metres on the model's flat garment). ``hold_from_frame`` is ``--hold-from-frame``: without
    ``gripper_xyz``, the hold is looked for in the frame (the topmost object that hangs, below
    an arm's narrow reach) before the nearest object is taken for the garment.

    Returns the CLI's JSON object as a dict: ``category`` (name; None: see ``reason``),
    ``garment``, ``vote_share``, ``label`` (1-based grasp point label), ``flat_xyz`` (its
    flat-garment coordinates, metres), ``estimate_xyz`` (a point between the labels: Algorithm
    1's mean of the labels it kept), ``frames``, ``frames_used``, ``frame_categories``,
    ``frame_labels``, ``skipped`` (the skipped frames and why), ``reason`` (``"no garment: …"``
    when no frame holds an object, none has a valid depth, or the object is unlike every
    garment training saw — a wall, a box —; ``"undecided: …"`` when the vote is below the
    threshold; None when a category is named), ``intrinsics`` / ``intrinsics_source`` /
    ``intrinsics_assumed``, ``stamp``, ``grasp_in_camera`` (where the garment is held in
    the camera frame) and, when ``regrasp`` is given, ``regrasp`` (the target's pixel and
    camera-frame point in ``located``, whether the camera sees it, every symmetric image, the
    registration's yaw, mirror, scale and fit) or ``regrasp_unavailable`` (why not). Frames
    without an object are skipped.
    """
    if not isinstance(model, Recognizer):
        model = load_model(model)
    d = _depth_frames(depth)
    m = None if mask is None else _as(mask, np.uint8, "mask", (2, 3))
    if intrinsics is not None and not isinstance(intrinsics, (str, os.PathLike)):
        intrinsics = tuple(float(v) for v in intrinsics)
    g = None if gripper_xyz is None else [float(v) for v in gripper_xyz]
    return model.recognize(d, m, intrinsics, g, None if regrasp is None else str(regrasp), bool(hold_from_frame))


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


def demo(out: Union[str, os.PathLike[str]] = "out/demo", labels: int = 6, edge_length: float = DEMO_EDGE_LENGTH,
         test_views: int = 30, previews: bool = False, synthetic: bool = False, verbose: bool = True) -> dict[str, Any]:
    """``drape demo``: the README's main job at a small scale — training, validation and test
    sets made by drape's generator with the paper-scale protocol (``labels`` grasp point labels
    per garment, ``edge_length`` metre meshes — by default ``drape demo``'s,
    ``drape::pipeline::demo::DEMO_EDGE_LENGTH`` —, ``test_views`` views per test capture), a model,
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
    regrasp: Optional[str] = None,
    hold_from_frame: bool = False,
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
        yield recognize(model, d, None, intrinsics, grip, regrasp, hold_from_frame)
