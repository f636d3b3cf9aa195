"""Input conversion: what the Rust side borrows without a copy, and clear errors otherwise."""

from __future__ import annotations

from typing import Any, Optional, Sequence

import numpy as np


def as_array(x: Any, dtype: Any, name: str, ndim: Sequence[int] | int | None = None, finite: bool = False) -> np.ndarray:
    """``x`` as a C-contiguous array of ``dtype``.

    A C-contiguous array that already has ``dtype`` is passed through (the Rust side borrows
    it without a copy); other numeric layouts and dtypes are converted (one copy). Non-numeric
    input raises ``TypeError``; a wrong number of dimensions or (with ``finite``) NaN/inf
    raises ``ValueError``.
    """
    if isinstance(x, np.ndarray):
        a = x
    else:
        try:
            a = np.asarray(x)
        except (TypeError, ValueError) as e:
            raise TypeError(f"{name} must be array-like numbers: {e}") from None
    if a.dtype.kind not in "biuf":
        raise TypeError(f"{name} must hold real numbers, got dtype {a.dtype}")
    if ndim is not None:
        allowed = (ndim,) if isinstance(ndim, int) else tuple(ndim)
        if a.ndim not in allowed:
            dims = " or ".join(f"{d}-D" for d in allowed)
            raise ValueError(f"{name} must be {dims}, got shape {a.shape}")
    dt = np.dtype(dtype)
    if a.dtype.kind == "f" and dt.kind in "ui":
        if not np.all(np.isfinite(a)) or not np.all(a == np.round(a)):
            raise ValueError(f"{name} must hold integers, got non-integral values")
    if dt.kind == "u" and a.dtype.kind in "if" and a.size and a.min() < 0:
        raise ValueError(f"{name} must be non-negative, got minimum {a.min()}")
    a = np.ascontiguousarray(a, dtype=dt)
    if finite and a.dtype.kind == "f" and not np.isfinite(a).all():
        bad = np.argwhere(~np.isfinite(a))[0]
        raise ValueError(f"{name} contains NaN or infinity (first at index {tuple(int(i) for i in bad)})")
    return a


def as_list(v: Optional[Sequence[Any]], kind: Any) -> Optional[list[Any]]:
    """``v`` with each element converted by ``kind`` (None stays None)."""
    return None if v is None else [kind(x) for x in v]
