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
marks = []
observer_running = threading.Event()
call_returned = threading.Event()


def observer():
    # Never blocks: whenever the calling thread lets the GIL go, this thread is the one waiting
    # for it. Each mark is one C call (StringIO.tell), made with the GIL held: where the calling
    # thread's event log ended at that moment.
    observer_running.set()
    while not call_returned.is_set():
        m = log.tell()
        if not marks or marks[-1] != m:
            marks.append(m)


def rust_call():
    observer_running.wait()
    # The profile hook, called right before and after each call of a built-in function, is C
    # code only (print into a StringIO), and no bytecode runs between it and the call, so no
    # other thread can run between an event and its record.
    sys.setprofile(functools.partial(print, sep="\t", file=log))
    try:
        out["value"] = eval(call, {"drape": drape, "np": np})
    except BaseException as e:  # reported below
        out["error"] = repr(e)
    finally:
        sys.setprofile(None)
        call_returned.set()


def is_target(fn):
    return any(fn == f"<built-in function {n}>" or fn.startswith(f"<built-in method {n} ") for n in names)


o = threading.Thread(target=observer)
t = threading.Thread(target=rust_call)
o.start()
t.start()
t.join()
o.join()
# The span of the log during the extension call: from the end of its c_call record to the start
# of its c_return. The observer left a mark in that span only if it ran while the calling thread
# was inside the extension function, which it can only if the call released the GIL.
inside, offset = [], 0
for line in log.getvalue().splitlines(keepends=True):
    f = line.rstrip("\n").split("\t")
    if len(f) == 3 and f[1] == "c_call" and is_target(f[2]):
        inside.append([offset + len(line), None])
    elif len(f) == 3 and f[1] in ("c_return", "c_exception") and is_target(f[2]) and inside and inside[-1][1] is None:
        inside[-1][1] = offset
    offset += len(line)
seen = any(a <= m <= b for a, b in inside if b is not None for m in marks)
print("error" if "error" in out else "ok", out.get("error", type(out.get("value")).__name__), seen)
"""


def _gil_observed(call: str, names: str, timeout: float = 600, attempts: int = 5):
    """Runs `call` (an expression of `drape` and `np`) in a worker thread of a fresh interpreter
    beside an observer thread that never blocks, synchronised by events: the observer starts
    first, the call begins once it runs, and the observer stops when the call has returned.
    Whether the observer ran while the calling thread was inside one of the built-in functions
    `names` (comma-separated) is read afterwards from the calling thread's event log and the
    observer's marks in it: a yes or no, not a count or a time.

    It is never yes when the call holds the GIL (no other thread can run then). When the call
    releases it, the observer runs unless the operating system leaves it off the CPU for the
    whole call (a loaded machine, a call of milliseconds): up to `attempts` interpreters are
    run, and one yes is the answer. Readers that accept a FIFO are tested by the deterministic
    handshake instead (`_gil_handshake`); model files and datasets refuse FIFOs."""
    import subprocess
    import sys

    for _ in range(attempts):
        r = subprocess.run([sys.executable, "-c", _OBSERVE, call, names], capture_output=True, text=True,
                           timeout=timeout)
        assert r.returncode == 0, r.stderr[-3000:]
        status, what, seen = r.stdout.split()
        assert status == "ok", what
        if seen == "True":
            return what, True
    return what, False


@pytest.fixture(scope="session")
def gil_observed():
    """`gil_observed(call, names)`: see `_gil_observed`."""
    return _gil_observed


@pytest.fixture(scope="session")
def gil_handshake():
    """`gil_handshake(tmp_path, call, payload)`: fails unless another Python thread runs while
    the Rust call `call` is inside Rust (see `_gil_handshake`)."""
    return _gil_handshake
