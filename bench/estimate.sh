#!/usr/bin/env bash
# Throughput of `estimate`, the online estimator (issue 7, "Benchmark"), as a multiple of real
# time at 10 kHz, and its compute time per revolution, for an RF, an ANN and an SVR model with its
# spread (issue 18: the SVR's companion forest is what an estimate with a spread costs):
#
#   bench/estimate.sh [REPEAT] [RUN]     (default 10, ds1_60kmh_4020n of the paper plan)
#
# 1. builds the release binary and examples/bench_online;
# 2. bench_online: the library, in memory (one simulated run fed in blocks of 4096 samples),
#    CPU time of the process, best of REPEAT (aim >= 1000x real time); it also writes the run as
#    CSV and the two models (trained on the run's batch samples, `az` inputs) to a temp dir;
# 3. the CLI from that CSV file: `slipsense estimate --model M.json recording.csv` and the same
#    rows through stdin (`estimate --model M.json - < recording.csv`), user + sys CPU time of the
#    process, best of REPEAT (aim >= 100x real time).
# CPU time, not wall time: the machine may be shared.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
repeat="${1:-10}"
run="${2:-ds1_60kmh_4020n}"
cd "$root"
lscpu | grep -E '^(Model name|CPU family|Model):' || true
target="${CARGO_TARGET_DIR:-$root/target}"
cargo build --release -q -p slipsense-cli --bins
cargo build --release -q -p slipsense --example bench_online
bin="$target/release/slipsense"
ex="$target/release/examples/bench_online"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

echo "== library (bench_online)"
"$ex" --run "$run" --repeat "$repeat" --out "$tmp" | tee "$tmp/lib.txt"
duration="$(awk '/^duration_s/ {print $2}' "$tmp/lib.txt")"
revs="$(awk '/^revolutions/ {print $2}' "$tmp/lib.txt")"
rows="$(($(wc -l < "$tmp/recording.csv") - 1))"

# Best user+sys CPU seconds of `repeat` runs of "$@" (stdout discarded; stdin from $STDIN_FILE).
cpu_best() {
  local best="" c
  for _ in $(seq "$repeat"); do
    /usr/bin/time -o "$tmp/time.txt" -f '%U %S' "$@" < "${STDIN_FILE:-/dev/null}" > "$tmp/out.csv" 2> /dev/null
    c="$(tail -1 "$tmp/time.txt" | awk '{print $1 + $2}')"
    if [ -z "$best" ] || awk -v a="$c" -v b="$best" 'BEGIN {exit !(a < b)}'; then best="$c"; fi
  done
  echo "$best"
}

echo "== CLI (slipsense estimate), $rows rows, $duration s of recording, $revs revolutions"
printf '%-40s %8s %12s %16s\n' "" "cpu s" "x real time" "us/revolution"
for m in rf ann svr; do
  for how in file stdin; do
    if [ "$how" = file ]; then
      c="$(STDIN_FILE=/dev/null cpu_best "$bin" estimate --model "$tmp/$m.json" "$tmp/recording.csv")"
    else
      c="$(STDIN_FILE="$tmp/recording.csv" cpu_best "$bin" estimate --model "$tmp/$m.json" -)"
    fi
    awk -v name="estimate, $m, $how" -v c="$c" -v d="$duration" -v r="$revs" \
      'BEGIN {printf "%-40s %8.3f %12.0f %16.1f\n", name, c, (c > 0 ? d / c : 0), 1e6 * c / r}'
  done
done
echo "(the estimates of the last run: $(($(wc -l < "$tmp/out.csv") - 1)) rows)"
