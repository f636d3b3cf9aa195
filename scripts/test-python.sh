#!/usr/bin/env bash
# Builds the drape wheel (maturin, release profile, abi3), installs it into the current Python,
# builds the Rust reference tool the bit-for-bit dense SIFT test compares against and the drape
# CLI the recognition tests compare against (DRAPE_CLI), and runs the Python test suite
# (crates/py_bindings/tests: scikit-learn's estimator checks, the CLI comparisons, the install of
# the built wheel into a fresh venv, ...), mypy over the package and mypy's stubtest of the
# extension against its stubs.
# Idempotent; exits non-zero on any failure.
# Uses CARGO_TARGET_DIR when set (the same directory as scripts/test.sh, so the stages are not
# rebuilt). PYTHON selects the interpreter (default python3).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$HOME/.cache/drape/target}
export CARGO_TERM_COLOR=never

for mod in maturin pytest numpy sklearn mypy ruff; do
  if ! "$PY" -c "import $mod" >/dev/null 2>&1; then
    echo "test-python: $PY lacks the module '$mod' (run scripts/install-test-deps.sh)" >&2
    exit 1
  fi
done

wheels="$CARGO_TARGET_DIR/drape-wheels"
rm -rf "$wheels"
"$PY" -m maturin build --release --manifest-path crates/py_bindings/Cargo.toml \
  --interpreter "$PY" --out "$wheels"
"$PY" -m pip install --quiet --force-reinstall --no-deps "$wheels"/drape-*.whl
# tests/test_install.py installs this wheel into a fresh venv.
export DRAPE_WHEEL_DIR="$wheels"

cargo build --release -p py_bindings --example dsift_reference
export DRAPE_DSIFT_REFERENCE="$CARGO_TARGET_DIR/release/examples/dsift_reference"
cargo build --release --bin drape
export DRAPE_CLI="$CARGO_TARGET_DIR/release/drape"

"$PY" -m ruff check crates/py_bindings
# The package's annotations type-check (its extension through the stubs).
"$PY" -m mypy crates/py_bindings/drape --config-file crates/py_bindings/pyproject.toml
# Run from the repository root so that `import drape` finds the installed wheel, not the
# source folder.
"$PY" -m pytest -q crates/py_bindings/tests "$@"

# The stubs and annotations describe the package and its extension (names, signatures,
# classes); run from a neutral directory so that the installed package is the one checked.
root=$PWD
(cd "$CARGO_TARGET_DIR" && "$PY" -m mypy.stubtest drape --mypy-config-file "$root/crates/py_bindings/pyproject.toml" \
  --allowlist "$root/crates/py_bindings/stubtest-allowlist.txt")
