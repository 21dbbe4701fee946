#!/usr/bin/env bash
# Writes core/tests/fixtures/lasa_bounds.json: every model's LASA metrics on
# all 30 shapes (ds-opt split, fitted and held-out demos) as
# `lfd-studio lasa` measures them, with ds-opt's published SEDS means beside
# them, for core/tests/core/lasa_ds.rs to hold every shape to (within 1 %).
# Rerun after an intended change of a model or a metric (~70 s).
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
LFD_LASA_DIR="$("$root/core/scripts/fetch-lasa.sh")"
export LFD_LASA_DIR
cd "$root"
out="$(mktemp -d)"
cargo run --release -q -p lfd-studio -- lasa --split ds-opt --no-figures --out "$out" >/dev/null
python3 - "$out/results.json" core/tests/fixtures/lasa_bounds.json <<'PY'
import json, sys
report = json.load(open(sys.argv[1]))
fixture = {
    "written_by": "core/scripts/lasa_bounds.sh",
    "protocol": report["protocol"],
    "peer": report["published_seds"],
    "results": [
        {k: r[k] for k in ("shape", "model", "set", "metrics")} for r in report["results"]
    ],
}
json.dump(fixture, open(sys.argv[2], "w"), indent=1, sort_keys=True)
PY
rm -r "$out"
echo "wrote core/tests/fixtures/lasa_bounds.json"
