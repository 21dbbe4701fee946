#!/usr/bin/env bash
# Sets up, builds and serves the studio on http://127.0.0.1:PORT (default
# 8080). On a fresh machine it installs the wasm target and wasm-bindgen CLI.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
port="${1:-${PORT:-8080}}"
"$here/build.sh"
echo
echo "lfd-studio is served at  http://127.0.0.1:$port/   (Ctrl+C stops it)"
exec python3 "$here/serve.py" "$here/dist" "$port"
