#!/usr/bin/env bash
# Runs every test of lfd-studio, installing what a fresh machine lacks.
# This is the README's test command; .ci/run calls exactly this.
#   installs → fmt → workspace tests natively (core, headless wgpu
#   snapshots, UI interaction, the bounded fuzz pass, doc tests) → the
#   kernels' tests again with their portable (SSE2) versions → core tests on
#   wasm32 under node → the SIMD page build → browser end-to-end tests in
#   Chromium; clippy lints every build of the workspace's crates on the way
#   (native and wasm32, every target: what `cargo clippy --all-targets`
#   covers).
# Every step runs even when an earlier one failed (one failure does not hide
# the others); each prints its duration at its end, and a table of all of
# them closes the run. The exit status is non-zero when any step failed.
set -euo pipefail
source "$(dirname "$0")/setup.sh"
cd "$ROOT"

run_started=$(date +%s)
summary=()
failed=()
logs="$(mktemp -d)"
trap 'rm -rf "$logs"' EXIT


# step NAME COMMAND…: runs COMMAND with errexit on (in a subshell, so a
# failure ends the step, not the run), then prints and records its time,
# and whether the compilers warned about this workspace's crates on the way
# (clippy's lints and rustc's: the `-D warnings` of CI).
step() {
  local name="$1" started rc seconds out warned
  shift
  started=$(date +%s)
  log "$name"
  out="$logs/step-${#summary[@]}.log"
  set +e
  (set -eo pipefail; "$@" 2>&1 | tee "$out")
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
  warned=$(grep -E '^warning: `lfd-(core|studio)` \(.*\) generated [0-9]+ warnings?' "$out" || true)
  if [ -n "$warned" ]; then
    summary+=("$(printf '%5s    FAILED  %s' "" "lints in: $name")")
    failed+=("lints ($name): $(echo "$warned" | sed 's/^warning: //' | paste -sd ';' -)")
  fi
}

installs() {
  ensure_rust_components
  ensure_wasm_target
  ensure_wasm_bindgen_cli
  ensure_node
  ensure_lasa
  ensure_python_mcap
  ensure_layouts
  ensure_headless_gpu
  ensure_chromium
  (cd "$ROOT/web" && npm install --no-audit --no-fund --silent)
}

wasm_tests() {
  CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_RUNNER=wasm-bindgen-test-runner \
    cargo test -p lfd-core --target wasm32-unknown-unknown --no-fail-fast --lib --tests "$@"
}

browser_tests() {
  cd "$ROOT/web"
  node --test e2e.test.mjs
}

# The installs export what later steps read (LFD_LASA_DIR, XDG_RUNTIME_DIR):
# they run in this shell, timed by hand.
log "installs (what a fresh machine lacks)"
installs_started=$(date +%s)
installs
installs_seconds=$(($(date +%s) - installs_started))
summary+=("$(printf '%5d s  ok      %s' "$installs_seconds" "installs")")
log "installs: ok in $installs_seconds s"

# Clippy inside the builds the tests need anyway: cargo runs a workspace
# crate's compiler through RUSTC_WORKSPACE_WRAPPER (as `cargo clippy` itself
# does), and clippy-driver compiles the crate as rustc would, linting it on
# the way. A separate `cargo clippy` would build every dependency a second
# time, in check mode (~5 min of a ~24 min run here, twice that on a busy
# machine). Lints keep the workspace's levels (warn): a warning does not
# stop the build (the tests still run), it fails the step's lint line below.
RUSTC_WORKSPACE_WRAPPER="$(rustup which clippy-driver 2>/dev/null || command -v clippy-driver)"
export RUSTC_WORKSPACE_WRAPPER
export CLIPPY_ARGS=""

step "format" cargo fmt --all -- --check
# ARCHITECTURE.md's "modules depend downward only", held: a circle of
# `use crate::…` between top-level modules fails the run.
step "module cycles" python3 "$ROOT/tests/module-cycles.py"
# Built, then run: the step times tell compiling from testing.
step "build (native tests)" cargo test --workspace --no-run
step "tests (native)" cargo test --workspace --no-fail-fast
# The kernels' any-x86-64 versions: on a machine with AVX-512 the run above
# tests only that one (the fingerprints hold every version to the same bits).
# Only the kernels' tests (the lib's fingerprints, `tests/kernels.rs`), with
# the core at opt-level 1: this build of it serves these small tests alone,
# and the kernels' sums are the same at every level.
step "kernel tests (native, portable kernels)" \
  cargo --config 'profile.dev.package."lfd-core".opt-level=1' \
  test -p lfd-core --features portable-kernels --no-fail-fast --lib --test kernels
step "build (wasm32 tests)" wasm_tests --no-run
step "tests (wasm32, node)" wasm_tests
# The SIMD page only: the scalar fallback is a second build of every crate
# (~6 min on a busy machine) for one browser test, which then says it is
# skipped; `web/build.sh` (as `web/serve.sh` runs it) builds both, and
# `node --test web/e2e.test.mjs` after it runs that test too.
step "page build (SIMD)" "$ROOT/web/build.sh" --simd-only
step "browser end-to-end tests (Chromium, WebGL2)" browser_tests

echo
echo "== step times (total $(($(date +%s) - run_started)) s)"
printf '%s\n' "${summary[@]}"
if [ "${#failed[@]}" -gt 0 ]; then
  echo "== FAILED:"
  printf '   %s\n' "${failed[@]}"
  exit 1
fi
log "all tests passed"
