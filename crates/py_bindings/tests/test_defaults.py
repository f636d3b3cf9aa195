"""The defaults that have one home in Rust: the package's wrappers and the stubs take them from
there (``cloth_sim::garment::DEFAULT_EDGE_LENGTH`` / ``DEFAULT_LAYER_GAP``, the demo's
``drape::pipeline::demo::DEMO_EDGE_LENGTH``), so no copy of the number can drift."""

from __future__ import annotations

import ast
import inspect
import pathlib

import numpy as np

import drape
from drape import _drape

PKG = pathlib.Path(drape.__file__).parent


def test_the_constants_are_the_rust_ones() -> None:
    assert drape.DEFAULT_EDGE_LENGTH == 0.015
    assert drape.DEFAULT_LAYER_GAP == 0.005
    # `drape demo`'s coarser mesh, which keeps the demo within its minutes.
    assert drape.DEMO_EDGE_LENGTH == 0.03
    # The Python floats read back as the Rust f32 values.
    assert np.float32(drape.DEFAULT_EDGE_LENGTH) == np.float32(0.015)
    assert _drape.DEFAULT_EDGE_LENGTH is drape.DEFAULT_EDGE_LENGTH


def test_the_wrappers_defaults_are_the_constants() -> None:
    t = inspect.signature(drape.template).parameters
    assert t["edge_length"].default == drape.DEFAULT_EDGE_LENGTH
    assert t["layer_gap"].default == drape.DEFAULT_LAYER_GAP
    assert inspect.signature(drape.demo).parameters["edge_length"].default == drape.DEMO_EDGE_LENGTH
    # Every public function of the package with an edge length or layer gap defaults to one of them.
    allowed = {drape.DEFAULT_EDGE_LENGTH, drape.DEFAULT_LAYER_GAP, drape.DEMO_EDGE_LENGTH, None}
    for name in drape.__all__:
        f = getattr(drape, name, None)
        if not callable(f) or inspect.isclass(f):
            continue
        for p in inspect.signature(f).parameters.values():
            if p.name in ("edge_length", "layer_gap") and p.default is not inspect.Parameter.empty:
                assert p.default in allowed, (name, p.name, p.default)


def _stub_defaults(cls: str | None, fn: str) -> dict[str, float]:
    """The defaults of ``fn`` in the stubs: a literal, or the name of one of ``_drape``'s constants
    (how the stubs spell a Rust default), resolved to its value."""
    tree = ast.parse((PKG / "_drape.pyi").read_text())
    scope: list[ast.stmt] = tree.body
    if cls is not None:
        scope = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == cls).body
    f = next(n for n in scope if isinstance(n, ast.FunctionDef) and n.name == fn)
    args = f.args.args[len(f.args.args) - len(f.args.defaults):]
    out: dict[str, float] = {}
    for a, d in zip(args, f.args.defaults):
        if isinstance(d, ast.Name):
            out[a.arg] = getattr(_drape, d.id)
        elif isinstance(d, ast.Constant) and isinstance(d.value, float):
            out[a.arg] = d.value
    return out


def test_the_stubs_defaults_are_the_constants() -> None:
    # The stubs name the constants (a literal copy could drift; stubtest cannot see pyo3's
    # non-literal defaults to catch it).
    assert "0.015" not in (PKG / "_drape.pyi").read_text()
    t = _stub_defaults("Garment", "template")
    assert t["edge_length"] == drape.DEFAULT_EDGE_LENGTH
    assert t["layer_gap"] == drape.DEFAULT_LAYER_GAP
    assert _stub_defaults(None, "demo")["edge_length"] == drape.DEMO_EDGE_LENGTH


def test_the_extension_defaults_are_the_constants() -> None:
    # Garment.template without the keywords meshes as with the constants: the same mesh.
    a = drape.Garment.template("shorts")
    b = drape.Garment.template("shorts", "M", drape.DEFAULT_EDGE_LENGTH, drape.DEFAULT_LAYER_GAP)
    c = drape.Garment.template("shorts", "M", 2 * drape.DEFAULT_EDGE_LENGTH, drape.DEFAULT_LAYER_GAP)
    assert np.array_equal(a.vertices, b.vertices)
    assert len(c.vertices) < len(a.vertices)
