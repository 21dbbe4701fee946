#!/usr/bin/env bash
# Builds the web studio into web/dist: wasm32 with the size profile, then the
# pinned wasm-bindgen CLI. Installs the wasm target and the CLI when missing.
# Prints the wasm size (raw and gzip).
set -euo pipefail
source "$(dirname "$0")/../tests/setup.sh"
cd "$ROOT"
ensure_wasm_target
ensure_layouts
ensure_wasm_bindgen_cli
profile="${LFD_WEB_PROFILE:-web-release}"
log "building the studio for wasm32 (profile $profile)"
cargo build -p lfd-studio --bin lfd-studio --target wasm32-unknown-unknown --profile "$profile"
out="$ROOT/web/dist"
rm -rf "$out"
mkdir -p "$out"
wasm-bindgen --target web --no-typescript --out-dir "$out" \
  "$CARGO_TARGET_DIR/wasm32-unknown-unknown/$profile/lfd-studio.wasm"
cp web/index.html "$out/"
raw=$(stat -c %s "$out/lfd-studio_bg.wasm")
gz=$(gzip -9 -c "$out/lfd-studio_bg.wasm" | wc -c)
log "wasm: $((raw / 1024)) KiB raw, $((gz / 1024)) KiB gzip → $out"
