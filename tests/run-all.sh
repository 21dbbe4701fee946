#!/usr/bin/env bash
# Runs every test of lfd-studio, installing what a fresh machine lacks.
# This is the README's test command; .ci/run calls exactly this.
#   fmt + clippy (native and wasm32) → workspace tests natively (core,
#   headless wgpu snapshots, UI interaction, doc tests) → the kernels' tests
#   again with their portable (SSE2) versions → core tests on wasm32
#   under node → web build → browser end-to-end tests in Chromium.
set -euo pipefail
source "$(dirname "$0")/setup.sh"
cd "$ROOT"

ensure_wasm_target
ensure_wasm_bindgen_cli
ensure_node
ensure_lasa
ensure_layouts
ensure_headless_gpu
ensure_chromium

log "format"
cargo fmt --all -- --check
log "clippy (native)"
cargo clippy --workspace --all-targets -- -D warnings
log "clippy (wasm32)"
cargo clippy -p lfd-core --target wasm32-unknown-unknown --lib --tests -- -D warnings
cargo clippy -p lfd-studio --target wasm32-unknown-unknown -- -D warnings

log "tests (native)"
cargo test --workspace
# The kernels' any-x86-64 versions: on a machine with AVX-512 the run above
# tests only that one (the fingerprints hold every version to the same bits).
log "kernel tests (native, portable kernels)"
cargo test -p lfd-core --features portable-kernels --lib --test gmm --test dtw --test dmp
log "tests (wasm32, node)"
CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_RUNNER=wasm-bindgen-test-runner \
  cargo test -p lfd-core --target wasm32-unknown-unknown --lib --tests

log "browser end-to-end tests (Chromium, WebGL2)"
"$ROOT/web/build.sh"
(cd "$ROOT/web" && npm install --no-audit --no-fund --silent && node --test e2e.test.mjs)
log "all tests passed"
