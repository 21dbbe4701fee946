#!/usr/bin/env bash
# Writes core/tests/fixtures/lasa_ds_metrics.json: the DS metrics of SEDS
# (both objectives) and CLF-DM on two LASA shapes, as `lasa_ds --json`
# prints them, for core/tests/lasa_ds.rs to hold the models to (a change of
# an algorithm shows; rounding does not). Rerun after an intended change.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
LFD_LASA_DIR="$("$root/core/scripts/fetch-lasa.sh")"
export LFD_LASA_DIR
cd "$root"
cargo run --release -q -p lfd-core --example lasa_ds -- --json --shapes Angle,CShape \
  | grep '^{' > core/tests/fixtures/lasa_ds_metrics.json
echo "wrote core/tests/fixtures/lasa_ds_metrics.json"
