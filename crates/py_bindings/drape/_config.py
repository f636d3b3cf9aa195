"""Stage configurations: keyword arguments merged onto the Rust defaults, unknown keys refused.

Python spells everything in snake_case with scikit-learn's words: enum values are lower-case
strings (``"minmax"``, ``"auto"``, ``"reference"``, ``"active_set"``, ``"l1"``) or one-key
mappings (``{"median_centred": {"range_m": 0.3}}``), and the Lasso weight is ``alpha``. The Rust
stages' serde names (``"MinMax"``, ``"Auto"``, ``lambda``) are translated here, in both
directions, and never reach the user. The configuration travels to the extension as JSON.
"""

from __future__ import annotations

import json
import re
from typing import Any, Mapping

from . import _drape

_DEFAULTS: dict[str, Any] = {}

# Every enum variant of the Rust configurations, by the key Python spellings reduce to.
_VARIANTS = [
    "Auto", "Wgpu", "Reference", "All", "Vulkan", "Gl", "Ideal", "Kinect",  # renderer, sensor
    "MinMax", "MedianCentred", "FixedRange",  # dense SIFT's depth mapping
    "ActiveSet", "Fista", "Ista", "Random", "WorstCoded",  # Lasso solvers, atom resampling
    "L1", "L2", "DualCd", "DualCdJoint", "OneVsRest", "CrammerSinger", "Smo", "Clarabel", "Same", "Columns",  # SVMs
]
_TO_RUST = {v.lower(): v for v in _VARIANTS}
_TO_PY = {"MinMax": "minmax", "OneVsRest": "ovr"}
_KEYS_TO_RUST = {"alpha": "lambda"}
_KEYS_TO_PY = {v: k for k, v in _KEYS_TO_RUST.items()}


def _snake(name: str) -> str:
    return _TO_PY.get(name) or re.sub(r"(?<=[a-z0-9])([A-Z])", r"_\1", name).lower()


def _variant(name: str) -> str | None:
    return _TO_RUST.get(name.replace("_", "").lower())


def to_python(v: Any) -> Any:
    """A configuration as the Rust side serialises it, in Python spelling."""
    if isinstance(v, dict):
        if len(v) == 1:
            (k, inner), = v.items()
            if k in _TO_RUST.values():
                return {_snake(k): to_python(inner)}
        return {_KEYS_TO_PY.get(k, k): to_python(x) for k, x in v.items()}
    if isinstance(v, list):
        return [to_python(x) for x in v]
    if isinstance(v, str) and v in _TO_RUST.values():
        return _snake(v)
    return v


def _to_rust(v: Any, base: Any) -> Any:
    """An override value in Python spelling, for the position whose default is ``base``."""
    if isinstance(v, str):
        # An enum position: the default is a Rust variant (unit, or one-key mapping), or an
        # empty Option. Plain string fields (a sensor name, a path) are left alone.
        enum_here = base is None or (isinstance(base, str) and base in _TO_RUST.values()) or (
            isinstance(base, dict) and len(base) == 1 and next(iter(base)) in _TO_RUST.values())
        r = _variant(v) if enum_here else None
        return v if r is None else r
    if isinstance(v, Mapping):
        if len(v) == 1:
            (k, inner), = v.items()
            base_is_variant = isinstance(base, dict) and len(base) == 1 and next(iter(base)) in _TO_RUST.values()
            enum_here = base is None or base_is_variant or (isinstance(base, str) and base in _TO_RUST.values())
            r = _variant(str(k)) if enum_here else None
            if r is not None:
                inner_base = base.get(r) if base_is_variant and isinstance(base, dict) else None
                return {r: _to_rust(inner, inner_base) if isinstance(inner, Mapping) else inner}
        return {_KEYS_TO_RUST.get(str(k), str(k)): _to_rust(x, None) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_to_rust(x, None) for x in v]
    return v


def _rust_defaults(stage: str) -> Any:
    if stage not in _DEFAULTS:
        _DEFAULTS[stage] = json.loads(_drape.default_config(stage))
    return json.loads(json.dumps(_DEFAULTS[stage]))


def defaults(stage: str) -> dict[str, Any]:
    """The default configuration of ``stage`` in Python spelling (a fresh dict): ``"drape"``,
    ``"render"``, ``"generate"``, ``"dome"``, ``"rotation"``, ``"intrinsics"``, ``"kinect"``,
    ``"dsift"``, ``"lasso"``, ``"dictionary"``, ``"pyramid"``, ``"linear_svm"``, ``"rbf_svm"``,
    ``"two_layer"``, ``"pipeline"`` (what ``drape train`` uses), ``"pipeline_small"``
    (``drape train --small``), ``"segment"``."""
    out = to_python(_rust_defaults(stage))
    assert isinstance(out, dict)
    return out


def _merge(base: Any, over: Any, path: str) -> Any:
    if isinstance(base, dict) and isinstance(over, Mapping) and not _is_variant_dict(over, base):
        out = dict(base)
        for k, v in over.items():
            rk = _KEYS_TO_RUST.get(k, k)
            if rk not in base or k in _KEYS_TO_PY:
                known = ", ".join(sorted(str(_KEYS_TO_PY.get(b, b)) for b in base))
                where = f"{path}.{k}" if path else k
                raise ValueError(f"unknown configuration key {where!r} (known: {known})")
            out[rk] = _merge(base[rk], v, f"{path}.{k}" if path else k)
        return out
    # Leaves, enums (switching variant or not) and Options.
    return _to_rust(over, base)


def _is_variant_dict(over: Mapping[str, Any], base: dict[str, Any]) -> bool:
    """``over`` names an enum variant (``{"median_centred": {...}}``) where ``base`` is a struct."""
    if len(over) != 1:
        return False
    (k,) = over.keys()
    return _KEYS_TO_RUST.get(k, k) not in base and _variant(k) is not None


def config_json(stage: str, overrides: Mapping[str, Any] | None = None, **kwargs: Any) -> str:
    """JSON text of ``stage``'s configuration with ``overrides`` and the keyword arguments that
    are not None applied (what the extension parses)."""
    cfg = _rust_defaults(stage)
    if overrides:
        cfg = _merge(cfg, overrides, "")
    given = {k: v for k, v in kwargs.items() if v is not None}
    if given:
        cfg = _merge(cfg, given, "")
    return json.dumps(cfg)


def config_json_raw(stage: str, **fields: Any) -> str:
    """As :func:`config_json` where None is a value (an Option left empty), not "the default"."""
    return json.dumps(_merge(_rust_defaults(stage), fields, ""))
