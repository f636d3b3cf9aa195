"""Shared fixtures: small garments and synthetic images, built once per session."""

import threading
import time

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


def _assert_gil_released(call):
    """Runs `call` in another thread and counts how often this thread gets round a busy loop
    meanwhile; with the GIL held it could only run within one switch interval (5 ms) of a call
    of several hundred ms, so it must reach a good fraction of the loop's rate alone."""
    started, done = threading.Event(), threading.Event()

    def work():
        started.set()
        call()
        done.set()

    th = threading.Thread(target=work)
    th.start()
    started.wait()
    t0 = time.perf_counter()
    during = 0
    while not done.is_set():
        during += 1
    elapsed = time.perf_counter() - t0
    th.join()
    # The same loop alone for the same time (the reference rate of this machine right now).
    alone, t1 = 0, time.perf_counter()
    while time.perf_counter() - t1 < elapsed:
        alone += 1
    assert elapsed > 0.05, "the call was too short to tell"
    assert during > 0.3 * alone, (during, alone, elapsed)


@pytest.fixture(scope="session")
def assert_gil_released():
    """`assert_gil_released(call)`: fails unless another Python thread keeps running during `call`."""
    return _assert_gil_released
