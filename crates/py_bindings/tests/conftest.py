"""Shared fixtures: small garments and synthetic images, built once per test run."""

import numpy as np
import pytest

import drape


@pytest.fixture(scope="session")
def towel():
    """The coarsest towel: a few hundred vertices, fast to drape and render."""
    return drape.template("towel", "S", edge_length=0.05)


@pytest.fixture(scope="session")
def textured():
    """A smooth 64 × 48 intensity image with structure at several scales."""
    y, x = np.mgrid[0:48, 0:64].astype(np.float32)
    img = 0.5 + 0.25 * np.sin(x * 0.31) * np.cos(y * 0.17) + 0.2 * np.sin((x + 2 * y) * 0.05)
    return np.ascontiguousarray(img, dtype=np.float32)


@pytest.fixture(scope="session")
def plane_scene():
    """A tilted square plate 1.5 m in front of a camera looking along +z (world = camera)."""
    s = 0.3
    v = np.array([[-s, -s, 1.4], [s, -s, 1.6], [s, s, 1.6], [-s, s, 1.4]], dtype=np.float32)
    f = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32)
    views = {
        "rotation": np.eye(3)[None].astype(np.float64),
        "translation": np.zeros((1, 3)),
        "height_group": np.array([0], dtype=np.uint8),
        "azimuth_deg": np.zeros(1),
        "elevation_deg": np.zeros(1),
    }
    return v, f, views


_HANDSHAKE = r"""
import os, sys, threading
import drape

fifo, payload_file, call = sys.argv[1], sys.argv[2], sys.argv[3]
payload = open(payload_file, "rb").read()
inside = threading.Event()
out = {}


def rust_call():
    inside.set()
    try:
        out["value"] = eval(call, {"drape": drape, "fifo": fifo, "np": __import__("numpy")})
    except BaseException as e:  # reported below
        out["error"] = repr(e)


t = threading.Thread(target=rust_call)
t.start()
inside.wait()
# The Rust call blocks reading the FIFO until this thread has written it: the call can finish
# only if this Python thread runs while the call is inside Rust, i.e. if it released the GIL.
with open(fifo, "wb") as f:
    f.write(payload)
t.join()
print("error" if "error" in out else "ok", out.get("error", type(out.get("value")).__name__))
"""


def _gil_handshake(tmp_path, call: str, payload: bytes, fifo_name: str = "input.fifo", timeout: float = 300):
    """Runs `call` (an expression of `drape` and `fifo`, the path of a FIFO) in a worker thread
    of a fresh interpreter while the main thread writes `payload` into the FIFO the call reads.
    Deterministic: with the GIL released the two meet; with it held they deadlock, the
    interpreter is killed after `timeout` (a deadlock guard, not a measurement) and the test
    fails. Returns the call's result type name."""
    import os
    import subprocess
    import sys

    tmp_path.mkdir(parents=True, exist_ok=True)
    fifo = tmp_path / fifo_name
    os.mkfifo(fifo)
    pl = tmp_path / "payload.bin"
    pl.write_bytes(payload)
    try:
        r = subprocess.run([sys.executable, "-c", _HANDSHAKE, str(fifo), str(pl), call], capture_output=True,
                           text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{call}: deadlock — the Rust call held the GIL while blocked on its input")
    assert r.returncode == 0, r.stderr[-3000:]
    status, what = r.stdout.split(maxsplit=1)
    assert status == "ok", what
    return what.strip()


_OBSERVE = r"""
import functools, io, sys, threading
import numpy as np
import drape

call, names = sys.argv[1], sys.argv[2].split(",")
log = io.StringIO()
out = {}


def rust_call():
    try:
        out["value"] = eval(call, {"drape": drape, "np": np})
    except BaseException as e:  # reported below
        out["error"] = repr(e)


def inside():
    # The last event of the calling thread: a call of the extension function not yet returned.
    last = log.getvalue().rsplit("\n", 2)[-2:][0].split("\t")
    return len(last) == 3 and last[1] == "c_call" and any(
        last[2] == f"<built-in function {n}>" or last[2].startswith(f"<built-in method {n} ")
        for n in names)


# The profile hook, called by the interpreter in the calling thread right before and after each
# call of a built-in function, is C code only (print into a StringIO): no bytecode runs in it,
# so no other thread can be scheduled between an event and its record.
threading.setprofile(functools.partial(print, sep="\t", file=log))
t = threading.Thread(target=rust_call)
t.start()
threading.setprofile(None)
seen = 0
# Counts the polls this thread makes while the calling thread is inside the extension function,
# which it can make only if the call released the GIL.
while t.is_alive():
    if inside():
        seen += 1
t.join()
print("error" if "error" in out else "ok", out.get("error", type(out.get("value")).__name__), seen)
"""


def _gil_observed(call: str, names: str, timeout: float = 600):
    """Runs `call` (an expression of `drape` and `np`) in a worker thread of a fresh interpreter
    while the main thread polls whether that thread is inside one of the built-in functions
    `names` (comma-separated). Returns the call's result type name and how many polls saw it
    inside: none when the call held the GIL throughout (no other thread can run then), one per
    poll of the call's duration when it released it. A count, not a time."""
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-c", _OBSERVE, call, names], capture_output=True, text=True,
                       timeout=timeout)
    assert r.returncode == 0, r.stderr[-3000:]
    status, what, seen = r.stdout.split()
    assert status == "ok", what
    return what, int(seen)


@pytest.fixture(scope="session")
def gil_observed():
    """`gil_observed(call, names)`: see `_gil_observed`."""
    return _gil_observed


@pytest.fixture(scope="session")
def gil_handshake():
    """`gil_handshake(tmp_path, call, payload)`: fails unless another Python thread runs while
    the Rust call `call` is inside Rust (see `_gil_handshake`)."""
    return _gil_handshake
