#!/usr/bin/env bash
# Shared set-up for the project's scripts (sourced, not run): a build cache
# outside the clone, and installers for what a fresh machine lacks.
# Everything is idempotent and quiet when already present.

export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/lfd-studio/target}"
export LFD_CACHE="${LFD_CACHE:-$HOME/.cache/lfd-studio}"
# The cache is rebuilt by CI, never edited in place: incremental artifacts
# only grow it (12 GB of 70 here before this).
export CARGO_INCREMENTAL=0
mkdir -p "$CARGO_TARGET_DIR" "$LFD_CACHE"
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

log() { echo "== $*" >&2; }

# The wasm-bindgen version the lock file pins (the CLI must match it exactly).
wasm_bindgen_version() {
  awk '/^name = "wasm-bindgen"$/ { getline; gsub(/version = |"/, ""); print; exit }' "$ROOT/Cargo.lock"
}

ensure_rust_components() {
  local component
  for component in clippy rustfmt; do
    if ! rustup component list --installed 2>/dev/null | grep -q "^$component"; then
      log "installing the $component component"
      rustup component add "$component"
    fi
  done
}

ensure_wasm_target() {
  if ! rustup target list --installed 2>/dev/null | grep -qx wasm32-unknown-unknown; then
    log "installing the wasm32-unknown-unknown target"
    rustup target add wasm32-unknown-unknown
  fi
}

ensure_wasm_bindgen_cli() {
  local want
  want="$(wasm_bindgen_version)"
  if [ "$(wasm-bindgen --version 2>/dev/null | awk '{print $2}')" != "$want" ]; then
    log "installing wasm-bindgen-cli $want (~2 min on 2 cores, ~5 on a busy machine; once)"
    # No --locked: its lock file wants a crate version this registry lacks.
    # No default features: they are a TLS stack for ureq (rustls and its
    # crypto: most of the ~24 min the default install took on a busy
    # machine), for HTTPS that nothing here uses — the test runner runs the
    # wasm tests in node. Only the two binaries the scripts call, optimised
    # at level 1: 2 min to build instead of 3, and the same output (its run
    # on the studio's wasm: 1.5 s instead of 1.2 s).
    CARGO_PROFILE_RELEASE_OPT_LEVEL=1 \
      cargo install wasm-bindgen-cli --version "$want" --force --no-default-features \
      --bin wasm-bindgen --bin wasm-bindgen-test-runner
  fi
}

apt_install() {
  # apt_install CHECK-COMMAND PACKAGE…: installs the packages when the check fails.
  local check="$1"
  shift
  if ! eval "$check" >/dev/null 2>&1; then
    log "installing $*"
    if [ ! -f /var/lib/apt/periodic/lfd-updated ]; then
      apt-get update -qq && mkdir -p /var/lib/apt/periodic && touch /var/lib/apt/periodic/lfd-updated
    fi
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "$@" >/dev/null
  fi
}

ensure_node() {
  apt_install "command -v node" nodejs
  apt_install "command -v npm" npm
}

# The character layouts the studio embeds (hanzi-writer-data medians, fetched
# with npm at build time, never committed): assets/layouts/layouts.json.
ensure_layouts() {
  ensure_node
  "$ROOT/assets/layouts/fetch.sh"
}

# Mesa's CPU Vulkan (lavapipe) for headless wgpu rendering without a GPU.
ensure_headless_gpu() {
  apt_install "test -e /usr/share/vulkan/icd.d/lvp_icd.x86_64.json || ls /usr/share/vulkan/icd.d/lvp_icd*.json" \
    mesa-vulkan-drivers libvulkan1 libegl1 libegl-mesa0 libgl1-mesa-dri
  # Mesa warns without a runtime dir.
  if [ -z "${XDG_RUNTIME_DIR:-}" ] || [ ! -d "$XDG_RUNTIME_DIR" ]; then
    export XDG_RUNTIME_DIR="${TMPDIR:-/tmp}/lfd-xdg-$(id -u)"
    mkdir -p -m 700 "$XDG_RUNTIME_DIR"
  fi
}

ensure_chromium() {
  apt_install "test -x /usr/bin/chromium" chromium
}

# The Python `mcap` package (PyPI), which a test reads the studio's MCAP
# files back with, in a venv under the cache folder.
ensure_python_mcap() {
  local venv="${LFD_CACHE:-$HOME/.cache/lfd-studio}/mcap-venv"
  if ! "$venv/bin/python" -c "import mcap" 2>/dev/null; then
    apt_install "python3 -c 'import ensurepip'" python3-venv
    log "installing the Python mcap package (the MCAP test reads with it)"
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet --disable-pip-version-check mcap==1.6.0
  fi
  LFD_MCAP_PYTHON="$venv/bin/python"
  export LFD_MCAP_PYTHON
}

ensure_lasa() {
  LFD_LASA_DIR="$("$ROOT/core/scripts/fetch-lasa.sh")"
  export LFD_LASA_DIR
}
