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

from typing import TYPE_CHECKING, Any, Mapping, Optional

# First: the runtime directory must be in place before Mesa is loaded (see _runtime).
from . import _runtime  # noqa: F401
from . import _drape
from . import types
from ._config import config_json as _config_json
from ._config import defaults
from ._drape import DEFAULT_EDGE_LENGTH, DEFAULT_LAYER_GAP, DEMO_EDGE_LENGTH, DrapeError, Garment, Recognizer
from ._types import DrapeResult, Fig7Curve, GenerateReport, Recognition, Shard, Views

# The public functions live in private submodules by stage; this module re-exports them.
from ._garments import catalogue, load_garment, template
from ._generate import (
    Renderer,
    _generate_cfg as _generate_cfg,  # drape.distributed and the benches build configurations with it
    apply_sensor,
    crop_to_mask,
    dome,
    drape,
    generate_dataset,
    generate_shard,
    render,
    rotation_capture,
)
from ._dataset import Dataset, read_shard, write_shard
from ._features import (
    DenseSift,
    dense_sift,
    depth_to_intensity,
    encode,
    label_pruning,
    load_codebook,
    save_codebook,
    spatial_pyramid_pool,
)
from ._recognize import (
    _train_cfg as _train_cfg,  # as _generate_cfg
    demo,
    fig7_curve,
    load_model,
    preview,
    recognize,
    recognize_stream,
    synthetic_dataset,
    train,
)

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
    "DEFAULT_EDGE_LENGTH", "DEFAULT_LAYER_GAP", "DEMO_EDGE_LENGTH",
    "catalogue", "Garment", "template", "load_garment", "drape",
    "dome", "rotation_capture", "Renderer", "render", "apply_sensor", "crop_to_mask",
    "generate_shard", "generate_dataset", "read_shard", "write_shard", "Dataset",
    "DenseSift", "dense_sift", "depth_to_intensity",
    "encode", "load_codebook", "save_codebook", "spatial_pyramid_pool", "label_pruning",
    "Recognizer", "load_model", "recognize", "recognize_stream", "train", "synthetic_dataset", "demo", "preview", "fig7_curve",
    "types", "SparseCoder", "DictionaryLearner", "SpatialPyramidPooling", "LinearSVC", "SVC",
    "TwoLayerClassifier",
    # Result types, importable from here as before (also from drape.types).
    "DrapeResult", "Fig7Curve", "GenerateReport", "Recognition", "Shard", "Views",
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


def config_json(stage: str, config: Optional[Mapping[str, Any]] = None) -> str:
    """The JSON text of ``stage``'s configuration (see :func:`defaults`) with ``config`` (Python
    spelling) applied, as the Rust stage reads it (e.g. ``drape train --config``)."""
    return _config_json(stage, config)
