#!/usr/bin/env bash
# Runs every test of lfd-studio, installing what a fresh machine lacks.
# This is the README's test command; .ci/run calls exactly this.
#   fmt + clippy (native and wasm32) → core tests native → core tests on
#   wasm32 under node → doc tests.
set -euo pipefail
source "$(dirname "$0")/setup.sh"
cd "$ROOT"

ensure_wasm_target
ensure_wasm_bindgen_cli
ensure_node
ensure_lasa

log "format"
cargo fmt --all -- --check
log "clippy (native)"
cargo clippy --workspace --all-targets -- -D warnings
log "clippy (wasm32)"
cargo clippy -p lfd-core --target wasm32-unknown-unknown --lib --tests -- -D warnings

log "tests (native)"
cargo test --workspace
log "tests (wasm32, node)"
CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_RUNNER=wasm-bindgen-test-runner \
  cargo test -p lfd-core --target wasm32-unknown-unknown --lib --tests
log "all tests passed"
