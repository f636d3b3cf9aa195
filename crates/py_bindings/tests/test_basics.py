"""Package metadata, configuration helpers and the error mapping of every main error path."""

import pathlib
import re

import numpy as np
import pytest

import drape


def test_version_matches_the_crate():
    cargo = pathlib.Path(__file__).resolve().parents[3] / "Cargo.toml"
    version = re.search(r'^version = "([^"]+)"', cargo.read_text(), re.M).group(1)
    assert drape.__version__ == version


def test_drape_error_is_an_exception_class():
    assert issubclass(drape.DrapeError, Exception)
    assert not issubclass(drape.DrapeError, ValueError)


def test_defaults_are_the_paper_settings():
    d = drape.defaults("dsift")
    assert (d["bin_size"], d["step"], d["fast"]) == (4, 4, True)
    dome = drape.defaults("dome")
    assert dome["ring_cameras"] == [9, 18, 36, 18, 9]
    assert drape.defaults("two_layer")["vote_threshold"] == 0.6


def test_unknown_config_key_is_refused():
    with pytest.raises(ValueError, match="unknown configuration key 'bin_sz'"):
        drape.DenseSift({"bin_sz": 3})
    with pytest.raises(TypeError, match="bin_sz"):
        drape.DenseSift(bin_sz=3)  # type: ignore[call-arg]
    with pytest.raises(ValueError, match='stage = "nope" is not one of'):
        drape.defaults("nope")


def test_out_of_domain_config_value_names_field_and_value():
    with pytest.raises(ValueError, match=r"step = 0 must be ≥ 1"):
        drape.DenseSift(step=0)


def test_wrong_dtype_raises_type_error(textured):
    with pytest.raises(TypeError, match="real numbers"):
        drape.DenseSift().extract(textured.astype(np.complex64))
    with pytest.raises(TypeError):
        drape.DenseSift().extract([["a", "b"], ["c", "d"]])
    # The Rust layer itself refuses a wrong dtype with TypeError (no silent cast).
    with pytest.raises(TypeError, match="float32"):
        drape._drape.DenseSift("").extract(textured.astype(np.float64))


def test_wrong_shape_raises_value_error(textured):
    with pytest.raises(ValueError, match="2-D"):
        drape.DenseSift().extract(textured.ravel())
    with pytest.raises(ValueError, match="too small"):
        drape.DenseSift().extract(np.zeros((5, 5), np.float32))
    # Non-contiguous input is refused by the Rust layer and converted by the Python one.
    with pytest.raises(ValueError, match="C-contiguous"):
        drape._drape.DenseSift("").extract(textured[:, ::2])
    f1 = drape.DenseSift().extract(textured[:, ::2])[1]
    f2 = drape.DenseSift().extract(np.ascontiguousarray(textured[:, ::2]))[1]
    np.testing.assert_array_equal(f1, f2)


def test_nan_raises_value_error_naming_the_pixel(textured):
    img = textured.copy()
    img[3, 7] = np.nan
    with pytest.raises(ValueError, match=r"x = 7, y = 3"):
        drape.DenseSift().extract(img)
    with pytest.raises(ValueError, match="NaN"):
        drape.LinearSVC().fit(np.array([[0.0, np.nan], [1.0, 1.0]]), [0, 1])


def test_unknown_garment_raises_value_error():
    with pytest.raises(ValueError, match=r'unknown garment "cape".*sweater'):
        drape.template("cape")
    with pytest.raises(ValueError, match="size"):
        drape.template("towel", "XXL")


def test_missing_and_corrupt_files(tmp_path):
    with pytest.raises(FileNotFoundError):
        drape.read_shard(tmp_path / "missing.mcap")
    with pytest.raises(FileNotFoundError):
        drape._drape.TwoLayer.load(str(tmp_path / "missing.model"))
    bad = tmp_path / "corrupt.model"
    bad.write_bytes(b"\x00garbage that is not a drape model file" * 10)
    with pytest.raises(drape.DrapeError, match="corrupt"):
        drape._drape.TwoLayer.load(str(bad))
    with pytest.raises(drape.DrapeError, match="not a usable drape model"):
        drape.Recognizer.load(str(bad))
    with pytest.raises(drape.DrapeError):
        drape.recognize(str(bad), np.ones((8, 8), np.float32))
    shard = tmp_path / "corrupt.mcap"
    shard.write_bytes(b"not an mcap file")
    with pytest.raises(drape.DrapeError, match="MCAP"):
        drape.read_shard(shard)
    cb = tmp_path / "corrupt.codebook"
    cb.write_bytes(b"nope")
    with pytest.raises(drape.DrapeError):
        drape.load_codebook(cb)


def test_unfitted_estimator_raises_not_fitted():
    from sklearn.exceptions import NotFittedError

    with pytest.raises(NotFittedError):
        drape.LinearSVC().predict(np.zeros((2, 2)))
    with pytest.raises(NotFittedError):
        drape.SVC().decision_function(np.zeros((2, 2)))
    with pytest.raises(NotFittedError):
        drape.SVC(probability=True).predict_proba(np.zeros((2, 2)))
    with pytest.raises(NotFittedError):
        drape.DictionaryLearner().transform(np.zeros((2, 2)))


def test_python_spelling_of_configurations():
    d = drape.defaults("dsift")
    assert d["depth_mapping"] == "minmax"
    assert drape.defaults("render")["backend"] == "auto"
    assert "alpha" in drape.defaults("lasso") and "lambda" not in drape.defaults("lasso")
    assert drape.defaults("lasso")["solver"] == "active_set"
    s = drape.DenseSift(depth_mapping={"median_centred": {"range_m": 0.3}}, step=3)
    assert s.config["depth_mapping"] == {"median_centred": {"range_m": 0.3}} and s.config["step"] == 3
    assert drape.Renderer(backend="reference").config["backend"] == "reference"
    # The Rust spellings are not the API, but a dict from `defaults` round-trips.
    assert drape.DenseSift(drape.defaults("dsift")).config == drape.defaults("dsift")
    with pytest.raises(ValueError, match="unknown configuration key 'dict.lambda'"):
        drape.train("nowhere", config={"dict": {"lambda": 0.1}})


def test_garment_survives_json_round_trip(towel):
    g = drape.Garment.from_json(towel.to_json())
    np.testing.assert_array_equal(g.vertices, towel.vertices)
    assert g.name == towel.name


def test_gil_is_released_while_rust_reads_a_file(tmp_path, gil_handshake):
    """Deterministic handshake: the Rust call blocks on its input (a FIFO) until another Python
    thread writes it, which that thread can do only while the GIL is released."""
    cb = tmp_path / "src.codebook"
    D = np.eye(4, 6, dtype=np.float32)
    drape.save_codebook(cb, D)
    assert gil_handshake(tmp_path, "drape.load_codebook(fifo)", cb.read_bytes()) == "ndarray"


def test_the_gil_handshake_tells_a_held_gil_from_a_released_one(tmp_path):
    """The handshake's controls: one C call that reads the FIFO to its end (system(3) running
    `cat`), made through ctypes once with the GIL released (CDLL) and once with it held
    (PyDLL), which must deadlock (the interpreter is killed after 10 s)."""
    from conftest import _gil_handshake

    read = "__import__('ctypes').{}(None).system(('cat ' + __import__('shlex').quote(fifo) + ' >/dev/null').encode())"
    assert _gil_handshake(tmp_path / "released", read.format("CDLL"), b"data", timeout=120) == "int"
    with pytest.raises(pytest.fail.Exception, match="deadlock"):
        _gil_handshake(tmp_path / "held", read.format("PyDLL"), b"data", timeout=10)


def test_extension_does_not_link_libpython():
    """Built with pyo3's `extension-module`: the interpreter provides the C API when it loads the
    extension, so interpreters without a shared libpython (static builds) import it too."""
    import shutil
    import subprocess

    import drape._drape as ext

    if not ext.__file__.endswith(".so") or shutil.which("readelf") is None:
        pytest.skip("ELF platforms with readelf only")
    dynamic = subprocess.run(["readelf", "-d", ext.__file__], capture_output=True, text=True, check=True).stdout
    needed = [line for line in dynamic.splitlines() if "(NEEDED)" in line]
    assert needed and not [n for n in needed if "libpython" in n], needed


def test_drape_imports_without_scikit_learn():
    """Only the estimators need scikit-learn; they say so when it is missing."""
    import subprocess
    import sys

    code = ("import sys; sys.modules['sklearn'] = None; import drape; drape.template('towel', 'S', edge_length=0.05)\n"
            "try:\n    drape.LinearSVC\nexcept ImportError as e:\n    print(e)")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert "needs scikit-learn: pip install 'drape[sklearn]'" in run.stdout


def test_import_gives_mesa_a_private_runtime_dir(tmp_path):
    # Headless machines leave XDG_RUNTIME_DIR unset, and Mesa's software renderers then print a
    # warning on every adapter probe; importing drape points it at a private (0700) directory,
    # and leaves a variable that is already set alone.
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "XDG_RUNTIME_DIR"}
    env["TMPDIR"] = str(tmp_path)
    code = (
        "import os, stat, drape; p = os.environ['XDG_RUNTIME_DIR']; st = os.stat(p); "
        "print(p, oct(stat.S_IMODE(st.st_mode)), st.st_uid == os.getuid())"
    )
    run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    path, mode, mine = run.stdout.split()
    assert path.startswith(str(tmp_path)) and mode == "0o700" and mine == "True"
    env["XDG_RUNTIME_DIR"] = str(tmp_path / "mine")
    code = "import os, drape; print(os.environ['XDG_RUNTIME_DIR'])"
    run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == str(tmp_path / "mine")


def test_the_gil_observer_tells_a_held_gil_from_a_released_one():
    """`time.sleep` releases the GIL, `sum` over a long range holds it: the observer sees the
    first from another thread, never the second."""
    from conftest import _gil_observed

    assert _gil_observed("__import__('time').sleep(0.3)", "sleep") == ("NoneType", True)
    assert _gil_observed("sum(range(30_000_000))", "sum") == ("int", False)
