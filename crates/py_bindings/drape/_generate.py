"""Simulation, rendering and dataset generation: the drape, the camera views, the renderer and
sensor model, and shards and datasets made as ``drape generate`` makes them."""

from __future__ import annotations

import json
import os
from typing import Any, Mapping, Optional, Sequence, Union, cast

import numpy as np

from . import _drape
from ._arrays import as_array as _as
from ._arrays import as_list as _list
from ._config import config_json as _cfg
from ._config import config_json as _config_json
from ._config import defaults
from ._drape import Garment
from ._types import DrapeResult, GenerateReport, Shard, Views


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
