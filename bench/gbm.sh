#!/usr/bin/env bash
# GBM fit benchmark: slipsense (Rust, release) against scikit-learn and LightGBM on the same rows.
#
#   bench/gbm.sh [DATA.csv] [--trees N] [--repeat R] [--skip-sklearn]
#
# DATA.csv: header x..,y (e.g. the Data Set 4 training rows). Without it, bench_gbm generates
# a synthetic 1553 x 60 set with a smooth nonlinear target and writes it to bench/out/, so all
# three fit the very same rows. Threads: 1 and 2 (a rayon pool on our side, n_jobs for
# LightGBM; sklearn's GBM is single-threaded). Prints one JSON line per run and the ratios.
# Python: $PYTHON if set, else bench/.venv (created with numpy, pandas, scikit-learn, lightgbm).
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=""; TREES=4295; REPEAT=1; SKIP=""
while [ $# -gt 0 ]; do
  case "$1" in
    --trees) TREES="$2"; shift 2 ;;
    --repeat) REPEAT="$2"; shift 2 ;;
    --skip-sklearn) SKIP="--skip-sklearn"; shift ;;
    *) DATA="$1"; shift ;;
  esac
done
PY="${PYTHON:-bench/.venv/bin/python}"
if [ -z "${PYTHON:-}" ] && [ ! -x "$PY" ]; then
  python3 -m venv bench/.venv
  bench/.venv/bin/pip install --quiet numpy pandas scikit-learn lightgbm threadpoolctl
fi
mkdir -p bench/out
cargo build --release --quiet -p slipsense --example bench_gbm
BIN=target/release/examples/bench_gbm
if [ -z "$DATA" ]; then
  DATA=bench/out/gbm_synthetic_1553x60.csv
  SRC=(--write-synthetic "$DATA")
else
  SRC=(--csv "$DATA")
fi
OUT=bench/out/gbm_results.jsonl
"$BIN" "${SRC[@]}" --trees "$TREES" --threads 1,2 --repeat "$REPEAT" --pred-out bench/out/gbm_slipsense_pred.csv | tee "$OUT"
"$PY" bench/gbm_bench.py "$DATA" --trees "$TREES" --threads 1,2 --repeat "$REPEAT" \
  --pred bench/out/gbm_slipsense_pred.csv $SKIP | tee -a "$OUT"
"$PY" - "$OUT" <<'PYEOF'
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
t = {(r["impl"], r["threads"]): r["seconds"] for r in rows}
for th in (1, 2):
    ours = t.get(("slipsense", th))
    for other in ("sklearn", "lightgbm"):
        if ours and (other, th) in t:
            print(f"threads={th}: {other} / slipsense = {t[(other, th)] / ours:.1f}x "
                  f"({t[(other, th)]:.2f} s vs {ours:.2f} s)")
PYEOF
