"""Stage configurations: keyword overrides merged onto the Rust defaults, unknown keys refused."""

from __future__ import annotations

import json
from typing import Any, Mapping

from . import _drape

_DEFAULTS: dict[str, Any] = {}


def defaults(stage: str) -> dict[str, Any]:
    """The default configuration of ``stage`` (a fresh dict; see ``_drape.default_config``)."""
    if stage not in _DEFAULTS:
        _DEFAULTS[stage] = json.loads(_drape.default_config(stage))
    return json.loads(json.dumps(_DEFAULTS[stage]))


def _merge(base: Any, over: Any, path: str) -> Any:
    if isinstance(base, dict) and isinstance(over, Mapping):
        out = dict(base)
        for k, v in over.items():
            if k not in base:
                known = ", ".join(sorted(base))
                where = f"{path}.{k}" if path else k
                raise ValueError(f"unknown configuration key {where!r} (known: {known})")
            out[k] = _merge(base[k], v, f"{path}.{k}" if path else k)
        return out
    # Leaves, enums switching variant (e.g. "Ideal" → {"Kinect": {...}}) and Options.
    return over


def config_json(stage: str, overrides: Mapping[str, Any] | None = None, **kwargs: Any) -> str:
    """JSON text of ``stage``'s configuration with ``overrides`` and ``kwargs`` applied."""
    cfg = defaults(stage)
    if overrides:
        cfg = _merge(cfg, overrides, "")
    if kwargs:
        cfg = _merge(cfg, kwargs, "")
    return json.dumps(cfg)
