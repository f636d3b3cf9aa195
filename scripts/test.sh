#!/usr/bin/env bash
# The README's second command: installs what the tests need (idempotent), then runs the whole
# test suite in the one profile the project uses for tests, benches and the wheel (release).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-test-deps.sh
# One persistent target directory outside the clone makes repeat runs incremental; a cold run
# (an empty directory) passes as well, in about 15 minutes on 2 cores.
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$HOME/.cache/drape/target}
export CARGO_TERM_COLOR=never
# Formatting first: it takes a second and says nothing about behaviour.
cargo fmt --all -- --check
# Clippy's default lints, less two the code departs from on purpose: `!(x > 0.0)` comparisons
# that refuse NaN with the rest, and index loops over several parallel arrays. (Kernels that
# take their arrays apart and bindings that mirror Python's keywords allow a long signature
# where they stand.)
cargo clippy --release --workspace --all-targets -- -D warnings \
  -A clippy::neg_cmp_op_on_partial_ord -A clippy::needless_range_loop
# The API documentation builds without a broken link or a malformed comment.
RUSTDOCFLAGS="-D warnings" cargo doc --release --workspace --no-deps
cargo test --release --workspace --no-fail-fast
# The Python package: builds the wheel into the same target directory, installs it, runs pytest.
bash scripts/test-python.sh
