#!/usr/bin/env bash
# Runs every test of lfd-studio, installing what a fresh machine lacks.
# This is the README's test command; .ci/run calls exactly this.
#   installs → fmt → clippy (native and wasm32) →
#   workspace tests natively (core, headless wgpu snapshots, UI interaction,
#   the bounded fuzz pass, doc tests) → the kernels' tests again with their
#   portable (SSE2) versions → core tests on wasm32 under node → the page
#   builds → browser end-to-end tests in Chromium.
# Every step runs even when an earlier one failed (one failure does not hide
# the others); each prints its duration at its end, and a table of all of
# them closes the run. The exit status is non-zero when any step failed.
set -euo pipefail
source "$(dirname "$0")/setup.sh"
cd "$ROOT"

run_started=$(date +%s)
summary=()
failed=()

# step NAME COMMAND…: runs COMMAND with errexit on (in a subshell, so a
# failure ends the step, not the run), then prints and records its time.
step() {
  local name="$1" started rc seconds
  shift
  started=$(date +%s)
  log "$name"
  set +e
  (set -e; "$@")
  rc=$?
  set -e
  seconds=$(($(date +%s) - started))
  if [ "$rc" -eq 0 ]; then
    log "$name: ok in ${seconds} s"
    summary+=("$(printf '%5d s  ok      %s' "$seconds" "$name")")
  else
    log "$name: FAILED (exit $rc) in ${seconds} s"
    summary+=("$(printf '%5d s  FAILED  %s' "$seconds" "$name")")
    failed+=("$name")
  fi
}

installs() {
  ensure_wasm_target
  ensure_wasm_bindgen_cli
  ensure_node
  ensure_lasa
  ensure_layouts
  ensure_headless_gpu
  ensure_chromium
  (cd "$ROOT/web" && npm install --no-audit --no-fund --silent)
}

clippy_wasm() {
  cargo clippy -p lfd-core --target wasm32-unknown-unknown --lib --tests -- -D warnings
  cargo clippy -p lfd-studio --target wasm32-unknown-unknown -- -D warnings
}

wasm_tests() {
  CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_RUNNER=wasm-bindgen-test-runner \
    cargo test -p lfd-core --target wasm32-unknown-unknown --no-fail-fast --lib --tests
}

browser_tests() {
  "$ROOT/web/build.sh"
  cd "$ROOT/web"
  node --test e2e.test.mjs
}

# The installs export what later steps read (LFD_LASA_DIR, XDG_RUNTIME_DIR):
# they run in this shell, timed by hand.
log "installs (what a fresh machine lacks)"
installs_started=$(date +%s)
installs
summary+=("$(printf '%5d s  ok      %s' "$(($(date +%s) - installs_started))" "installs")")
log "installs: ok in $(($(date +%s) - installs_started)) s"

step "format" cargo fmt --all -- --check
step "clippy (native)" cargo clippy --workspace --all-targets -- -D warnings
step "clippy (wasm32)" clippy_wasm
step "tests (native)" cargo test --workspace --no-fail-fast
# The kernels' any-x86-64 versions: on a machine with AVX-512 the run above
# tests only that one (the fingerprints hold every version to the same bits).
# Only the kernels' modules: the rest of the core does not change with it.
step "kernel tests (native, portable kernels)" \
  cargo test -p lfd-core --features portable-kernels --no-fail-fast --lib --test core -- gmm:: dtw:: dmp::
step "tests (wasm32, node)" wasm_tests
step "browser end-to-end tests (Chromium, WebGL2)" browser_tests

echo
echo "== step times (total $(($(date +%s) - run_started)) s)"
printf '%s\n' "${summary[@]}"
if [ "${#failed[@]}" -gt 0 ]; then
  echo "== FAILED: ${failed[*]}"
  exit 1
fi
log "all tests passed"
