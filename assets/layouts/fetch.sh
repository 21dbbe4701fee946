#!/usr/bin/env bash
# Writes assets/layouts/layouts.json: the stroke medians of the characters
# the studio ships, taken from the npm package hanzi-writer-data@2.0.1 (Make
# Me A Hanzi, from Arphic's fonts; Arphic Public License, ARPHICPL.TXT here).
# The data set itself is never committed: this runs at build time (web
# build, serve, test command) and does nothing when the file is current.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
out="$here/layouts.json"
chars="$here/characters.txt"
if [ -f "$out" ] && [ "$out" -nt "$chars" ] && [ "$out" -nt "$0" ]; then
  exit 0
fi
cache="${LFD_CACHE:-$HOME/.cache/lfd-studio}/hanzi-writer-data"
mkdir -p "$cache"
tarball="$cache/hanzi-writer-data-2.0.1.tgz"
if [ ! -f "$tarball" ]; then
  (cd "$cache" && npm pack hanzi-writer-data@2.0.1 --silent >/dev/null)
fi
python3 - "$tarball" "$chars" "$out" <<'PY'
import json, sys, tarfile
tarball, chars_file, out = sys.argv[1:]
lines = open(chars_file, encoding="utf-8").read().splitlines()
wanted = [c for line in lines if not line.startswith("#") for c in line.split()]
layouts = {}
with tarfile.open(tarball) as tar:
    for c in wanted:
        data = json.load(tar.extractfile(f"package/{c}.json"))
        layouts[c] = data["medians"]
json.dump({
    "source": "hanzi-writer-data 2.0.1 (npm), stroke medians; Arphic Public License (ARPHICPL.TXT)",
    "box": "1024 units, y up, baseline at y = -124 (hanzi-writer draws y' = 900 - y)",
    "characters": layouts,
}, open(out, "w", encoding="utf-8"), ensure_ascii=False, separators=(",", ":"))
print(f"wrote {out}: {len(layouts)} characters", file=sys.stderr)
PY
