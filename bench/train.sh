#!/usr/bin/env bash
# `slipsense train` against the fit call of the tool a user would otherwise pick (issue 18,
# item 3), side by side in one run on the same machine and the same rows:
#
#   bench/train.sh [REPEAT] [SAMPLES.csv]     (default 3; the paper campaign's samples)
#
# - ours: the whole `slipsense train` process, spread on (the default), wall clock from process
#   start to the model file written, best of REPEAT; the peers: `fit` alone
#   (bench/train_bench.py), best of REPEAT;
# - SVR on every row, inputs ax,ay,az (2218 x 60 on the paper campaign) against scikit-learn's
#   SVR (libsvm); aim <= 1.5x;
# - GBM on every row, ax,ay,az, against LightGBM's default-bin fit (255 bins) at 2 threads;
#   aim <= 1x;
# - GBM on the first 473 rows, az (473 x 20), against scikit-learn's GradientBoostingRegressor;
#   aim >= 20x faster.
# Prints the CPU first. The machine may be shared: run it a few times and look at the spread.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
repeat="${1:-3}"
# shellcheck source=bench/venv.sh
source "$here/venv.sh"
cd "$root"
cargo build --release -q -p slipsense-cli --bins
target="${CARGO_TARGET_DIR:-$root/target}"
bin="$target/release/slipsense"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
samples="${2:-}"
if [ -z "$samples" ]; then
  "$bin" simulate --plan paper --out "$tmp/campaign" > /dev/null
  "$bin" preprocess "$tmp/campaign" --out "$tmp/samples.csv" > /dev/null 2>&1
  samples="$tmp/samples.csv"
fi
head -n 474 "$samples" > "$tmp/first473.csv"
lscpu | grep -E '^(Model name|CPU family|Model):' || true

"$PY" - "$bin" "$samples" "$tmp" "$repeat" "$here/train_bench.py" <<'PYEOF'
import json, subprocess, sys, time

bin_, samples, tmp, repeat, script = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), sys.argv[5]


def ours(model, inputs, path):
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run([bin_, "train", "--samples", path, "--model", model, "--inputs", inputs,
                        "--out", f"{tmp}/{model}.json"], check=True, capture_output=True)
        best = min(best, time.perf_counter() - t0)
    return best


def peer(only, inputs, path):
    out = subprocess.run([sys.executable, script, path, "--inputs", inputs, "--repeat", str(repeat),
                          "--only", only], check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])["seconds"]


rows = [
    ("svr", "ax,ay,az", samples, "svr", "scikit-learn SVR fit", 1.5),
    ("gbm", "ax,ay,az", samples, "lightgbm", "LightGBM fit, 255 bins, 2 threads", 1.0),
    ("gbm", "az", f"{tmp}/first473.csv", "gbr", "scikit-learn GBR fit", 1 / 20),
]
print(f"{'train (whole process, spread on)':<44} {'ours s':>8} {'peer s':>8} {'ours/peer':>10} {'aim':>8}")
for model, inputs, path, only, name, aim in rows:
    a, b = ours(model, inputs, path), peer(only, inputs, path)
    label = f"{model} {inputs} vs {name}"
    print(f"{label:<44} {a:8.3f} {b:8.3f} {a / b:10.3f} {'<= %.3g' % aim:>8}", flush=True)
PYEOF
