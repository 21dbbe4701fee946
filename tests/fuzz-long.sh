#!/usr/bin/env bash
# The fuzzer's long run (a measurement a user runs; CI runs a bounded pass):
# CHUNKS chunks of 20 000 cases on PROCS processes side by side, seeds
# FIRST, FIRST+1, …, each chunk's report in $LOG_DIR/chunk.<seed>; then the
# totals and the case mix per mode (the table in docs/fuzz.md).
#   tests/fuzz-long.sh [CHUNKS=50] [PROCS=2] [FIRST=1]      # 1 M cases
#   tests/fuzz-long.sh --report                             # totals only
set -euo pipefail
source "$(dirname "$0")/setup.sh"
cd "$ROOT"
LOG_DIR="${LOG_DIR:-$ROOT/target/fuzz-long}"
report() {
  python3 - "$LOG_DIR" <<'EOF'
import glob, re, sys
totals = dict(cases=0, loaded=0, over=0, failures=0)
mix, slowest, seeds, failed = {}, 0.0, [], []
for path in sorted(glob.glob(f"{sys.argv[1]}/chunk.*")):
    text = open(path).read()
    s = re.search(r"(\d+) cases in (\d+) s: (\d+) sessions loaded, .*?slowest case ([\d.]+) s, "
                  r"(\d+) cases over 1 s, (\d+) failures", text)
    if not s:
        continue  # a chunk still running
    seeds.append(int(path.rsplit(".", 1)[1]))
    totals["cases"] += int(s.group(1)); totals["loaded"] += int(s.group(3))
    totals["over"] += int(s.group(5)); totals["failures"] += int(s.group(6))
    slowest = max(slowest, float(s.group(4)))
    failed += [l for l in text.splitlines() if l.startswith("  case ") and not l.startswith("  case mix")]
    for part in re.search(r"case mix: (.*)", text).group(1).split("; "):
        name, rest = part.split(": ", 1)
        row = mix.setdefault(name, [0, 0, 0])
        for i, n in enumerate(re.findall(r"(\d+) \w+", rest)):
            row[i] += int(n)
print(f"{len(seeds)} chunks (seeds {min(seeds, default=0)}–{max(seeds, default=0)}): "
      f"{totals['cases']} cases, {totals['loaded']} sessions loaded, {totals['failures']} failures, "
      f"{totals['over']} cases over 1 s, slowest {slowest:.2f} s")
print("| mode | cases | sessions loaded | actions |\n|---|---|---|---|")
for name, (c, l, a) in mix.items():
    print(f"| {name} | {c} | {l} | {a} |")
for line in failed:
    print(line)
EOF
}
if [ "${1:-}" = "--report" ]; then report; exit 0; fi
CHUNKS="${1:-50}" PROCS="${2:-2}" FIRST="${3:-1}"
mkdir -p "$LOG_DIR"
log "building the release binary"
cargo build --release -p lfd-studio --bin lfd-studio
# A copy: a rebuild during the run must not change the binary under it.
bin="$LOG_DIR/lfd-studio-fuzz"
cp "$CARGO_TARGET_DIR/release/lfd-studio" "$bin"
worker() {
  local seed=$(( FIRST + $1 ))
  while [ "$seed" -lt $(( FIRST + CHUNKS )) ]; do
    "$bin" fuzz --cases 20000 --seed "$seed" > "$LOG_DIR/chunk.$seed" 2>&1 || true
    seed=$(( seed + PROCS ))
  done
}
log "$CHUNKS chunks of 20 000 cases on $PROCS processes, logs in $LOG_DIR"
for p in $(seq 0 $(( PROCS - 1 ))); do worker "$p" & done
wait
report
