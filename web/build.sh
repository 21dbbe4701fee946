#!/usr/bin/env bash
# Builds the web studio into web/dist (SIMD build) and web/dist/scalar (the
# fallback; not with --simd-only): wasm32 with the size profile, then the pinned wasm-bindgen CLI. Installs the wasm target and the CLI when missing.
# Prints the wasm size (raw and gzip).
set -euo pipefail
source "$(dirname "$0")/../tests/setup.sh"
cd "$ROOT"
ensure_wasm_target
ensure_layouts
ensure_wasm_bindgen_cli
profile="${LFD_WEB_PROFILE:-web-release}"
# `--simd-only`: the SIMD build alone (CI: the scalar one is a second
# full build of every crate, ~6 min on a busy 2-core machine).
simd_only=false
[ "${1:-}" = "--simd-only" ] && simd_only=true
out="$ROOT/web/dist"
rm -rf "$out"
mkdir -p "$out"
# Two builds: with wasm SIMD (simd128: every current browser; the hot
# kernels vectorise) and without, in its own cache (other RUSTFLAGS would
# rebuild everything each time). The page loads the SIMD build where
# WebAssembly.validate accepts a SIMD probe, the scalar one elsewhere.
log "building the studio for wasm32 with simd128 (profile $profile)"
RUSTFLAGS="-C target-feature=+simd128" \
  cargo build -p lfd-studio --bin lfd-studio --target wasm32-unknown-unknown --profile "$profile"
wasm-bindgen --target web --no-typescript --out-dir "$out" \
  "$CARGO_TARGET_DIR/wasm32-unknown-unknown/$profile/lfd-studio.wasm"
if [ "$simd_only" = false ]; then
  log "building the scalar fallback (profile $profile)"
  mkdir -p "$out/scalar"
  CARGO_TARGET_DIR="$CARGO_TARGET_DIR-scalar" \
    cargo build -p lfd-studio --bin lfd-studio --target wasm32-unknown-unknown --profile "$profile"
  wasm-bindgen --target web --no-typescript --out-dir "$out/scalar" \
    "$CARGO_TARGET_DIR-scalar/wasm32-unknown-unknown/$profile/lfd-studio.wasm"
fi
cp web/index.html web/worker.js "$out/"
# Precompressed twins: serve.py sends them to browsers that accept gzip.
for f in "$out"/lfd-studio_bg.wasm "$out"/lfd-studio.js "$out"/scalar/lfd-studio_bg.wasm "$out"/scalar/lfd-studio.js; do
  if [ -f "$f" ]; then gzip -9 -k -f "$f"; fi
done
for wasm in "$out/lfd-studio_bg.wasm" "$out/scalar/lfd-studio_bg.wasm"; do
  if [ ! -f "$wasm" ]; then continue; fi
  raw=$(stat -c %s "$wasm")
  gz=$(gzip -9 -c "$wasm" | wc -c)
  log "wasm: $((raw / 1024)) KiB raw, $((gz / 1024)) KiB gzip → $wasm"
done
