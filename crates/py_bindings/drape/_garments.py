"""Garments: the built-in templates and user meshes."""

from __future__ import annotations

import os

from . import _drape, _types
from ._drape import DEFAULT_EDGE_LENGTH, DEFAULT_LAYER_GAP, Garment


def catalogue() -> list[_types.CatalogueEntry]:
    """The built-in garment templates (name, category, label count, openings, sizes, the
    paper's largest label distance in cm)."""
    return _drape.catalogue()


def template(name: str, size: str = "M", edge_length: float = DEFAULT_EDGE_LENGTH,
             layer_gap: float = DEFAULT_LAYER_GAP) -> Garment:
    """The built-in garment ``name`` (see :func:`catalogue`) meshed at ``edge_length`` metres
    with ``layer_gap`` metres between its layers (the defaults are the Rust templates',
    ``cloth_sim::garment::DEFAULT_EDGE_LENGTH`` and ``DEFAULT_LAYER_GAP``); an unknown name
    raises ValueError."""
    return Garment.template(name, size, edge_length, layer_gap)


def load_garment(obj: str | os.PathLike[str], labels: str | os.PathLike[str]) -> Garment:
    """A user garment from an OBJ mesh and its labels JSON file."""
    return Garment.load(os.fspath(obj), os.fspath(labels))
