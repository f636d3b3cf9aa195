"""The wheel installs and imports in a fresh virtual environment.

`scripts/test-python.sh` builds the wheel once (abi3, `extension-module`) and names its folder
in DRAPE_WHEEL_DIR; this test installs that very wheel with `pip install --no-index
--find-links` into a new `python -m venv` (with the system site-packages, for numpy, since the
install is offline) and imports and uses it there. Rebuilding from source for the test would
add a full release build (many minutes) to every run; set DRAPE_TEST_SOURCE_INSTALL=1 to also
run `pip install ./crates/py_bindings` from a clean export of the committed tree.
"""

import os
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]

SMOKE = r"""
import sys, numpy as np, drape, drape._drape
assert drape.__file__.startswith(sys.prefix), (drape.__file__, sys.prefix)
img = np.random.default_rng(0).random((40, 40)).astype(np.float32)
frames, desc = drape.dense_sift(img)
assert desc.shape[1] == 128 and len(desc) > 0
print(drape.__version__, drape._drape.__file__)
"""


def _venv(tmp_path: pathlib.Path) -> pathlib.Path:
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(venv)], check=True)
    return venv / ("Scripts" if os.name == "nt" else "bin") / "python"


def _smoke(py: pathlib.Path, cwd: pathlib.Path) -> str:
    r = subprocess.run([str(py), "-c", SMOKE], capture_output=True, text=True, cwd=cwd)
    assert r.returncode == 0, r.stderr[-3000:]
    return r.stdout


def test_built_wheel_installs_into_a_fresh_venv(tmp_path):
    wheels = os.environ.get("DRAPE_WHEEL_DIR")
    if not wheels:
        pytest.fail("DRAPE_WHEEL_DIR must name the folder of the built wheel (scripts/test-python.sh sets it)")
    found = sorted(pathlib.Path(wheels).glob("drape-*.whl"))
    assert len(found) == 1, found
    # One wheel for every CPython ≥ 3.9: the stable ABI.
    assert "-cp39-abi3-" in found[0].name, found[0].name
    py = _venv(tmp_path)
    # Into the venv itself (--ignore-installed: the interpreter running the tests has drape too);
    # its one dependency, numpy, comes from the system site-packages, which `pip check` confirms.
    r = subprocess.run([str(py), "-m", "pip", "install", "--quiet", "--no-index", "--find-links", wheels,
                        "--ignore-installed", "--no-deps", "drape"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-3000:]
    r = subprocess.run([str(py), "-m", "pip", "check"], capture_output=True, text=True)
    assert r.returncode == 0 or "drape" not in r.stdout, r.stdout
    out = _smoke(py, tmp_path)
    assert str(tmp_path / "venv") in out


@pytest.mark.skipif(os.environ.get("DRAPE_TEST_SOURCE_INSTALL") != "1",
                    reason="a full release build from source; set DRAPE_TEST_SOURCE_INSTALL=1")
def test_pip_install_from_a_clean_checkout(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", "HEAD"], capture_output=True, check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(src)], input=archive, check=True)
    py = _venv(tmp_path)
    r = subprocess.run([str(py), "-m", "pip", "install", "--quiet", str(src / "crates" / "py_bindings")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-3000:]
    _smoke(py, tmp_path)
