"""The shapes of drape's results (``TypedDict``s and dataclasses), for annotations:
``from drape.types import Recognition``."""

from ._types import (
    CameraIntrinsics,
    CatalogueEntry,
    DatasetFeatures,
    DrapeResult,
    Fig7Curve,
    GarmentLabel,
    GenerateReport,
    Geometry,
    Intrinsics,
    Located,
    Manifest,
    ManifestShard,
    Material,
    ModelGarment,
    PointEstimate,
    PointHypothesis,
    Recognition,
    Shard,
    ShardMeta,
    Stamp,
    TrainingSummary,
    Views,
)

__all__ = [
    "CatalogueEntry", "GarmentLabel", "Material", "ShardMeta", "TrainingSummary", "Geometry", "DrapeResult", "Views",
    "Intrinsics", "Shard", "ManifestShard", "Manifest", "GenerateReport", "Recognition", "ModelGarment",
    "DatasetFeatures", "Fig7Curve", "PointEstimate", "PointHypothesis", "CameraIntrinsics", "Stamp", "Located",
]
