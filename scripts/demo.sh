#!/usr/bin/env bash
# The README's first command: builds drape (release) and runs its main job on the built-in
# garments. Needs only the Rust toolchain; rendering falls back to the CPU when no GPU exists.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$HOME/.cache/drape/target}
cargo build --release --bin drape
exec "$CARGO_TARGET_DIR/release/drape" demo --out out/demo "$@"
