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
# Clippy's default lints, less four the code departs from on purpose: `!(x > 0.0)` comparisons
# that refuse NaN with the rest, index loops over several parallel arrays, and (until the
# configuration and argument structs are reorganised) long signatures and nested types.
cargo clippy --release --workspace --all-targets -- -D warnings \
  -A clippy::neg_cmp_op_on_partial_ord -A clippy::needless_range_loop \
  -A clippy::too_many_arguments -A clippy::type_complexity
cargo test --release --workspace --no-fail-fast
# The Python package: builds the wheel into the same target directory, installs it, runs pytest.
bash scripts/test-python.sh
