"""Datasets on disk: MCAP shards and the lazy ``Dataset`` of a directory."""

from __future__ import annotations

import json
import os
from typing import Any, Iterator, Mapping, Optional, Union

import numpy as np

from . import _drape, _types
from ._arrays import as_array as _as
from ._types import Shard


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
