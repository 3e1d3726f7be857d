#!/usr/bin/env bash
# GBM fit benchmark: slipsense (Rust, release) against scikit-learn and LightGBM (default 255
# bins, and exact: one bin per value) on the same rows, in one run, at 1 and 2 threads.
#
#   bench/gbm.sh [DATA.csv | --synthetic] [--trees N] [--repeat R] [--skip-sklearn]
#
# Rows: by default the Table II Data Set 4 training rows (inputs ax,ay,az, min-max scaled, as
# the GBM sees them; 1553 x 60), which bench_gbm simulates and writes to bench/out/;
# --synthetic: a synthetic 1553 x 60 set with a smooth nonlinear target; DATA.csv: any header
# x..,y file. All fit the very same rows. Threads: 1 and 2 (a rayon pool on our side, n_jobs for
# LightGBM; sklearn's GBM is single-threaded, so its two runs show the machine's noise). Our
# fit's predictions are checked against bench/ref/gbm_ds4_4295_pred_before.csv (the GBM before
# issue 8) when the rows and tree count are that file's. Prints one JSON line per run (wall and
# CPU seconds), the load average before and after, and the ratios (wall; CPU where both have it:
# on a loaded machine CPU time is the steadier figure at 1 thread).
# Python: $PYTHON if set, else bench/.venv (created with numpy, pandas, scikit-learn, lightgbm).
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=""; TREES=4295; REPEAT=1; SKIP=""; SYN=""
while [ $# -gt 0 ]; do
  case "$1" in
    --synthetic) SYN=1; shift ;;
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
BIN="${CARGO_TARGET_DIR:-target}/release/examples/bench_gbm"
CHECK=()
if [ -n "$SYN" ]; then
  DATA=bench/out/gbm_synthetic_1553x60.csv
  SRC=(--write-rows "$DATA")
elif [ -z "$DATA" ]; then
  DATA=bench/out/gbm_ds4_1553x60.csv
  SRC=(--dataset4 --write-rows "$DATA")
  [ "$TREES" = 4295 ] && CHECK=(--check bench/ref/gbm_ds4_4295_pred_before.csv)
else
  SRC=(--csv "$DATA")
fi
OUT=bench/out/gbm_results.jsonl
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
"$BIN" "${SRC[@]}" --trees "$TREES" --threads 1,2 --repeat "$REPEAT" "${CHECK[@]}" \
  --pred-out bench/out/gbm_slipsense_pred.csv | tee "$OUT"
"$PY" bench/gbm_bench.py "$DATA" --trees "$TREES" --threads 1,2 --repeat "$REPEAT" \
  --pred bench/out/gbm_slipsense_pred.csv $SKIP | tee -a "$OUT"
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
"$PY" - "$OUT" <<'PYEOF'
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
t = {(r["impl"], r["threads"]): r["seconds"] for r in rows}
c = {(r["impl"], r["threads"]): r.get("cpu_seconds") for r in rows}
for th in (1, 2):
    ours = t.get(("slipsense", th))
    for other in ("sklearn", "lightgbm", "lightgbm_exact"):
        if ours and (other, th) in t:
            cpu = ""
            if c.get(("slipsense", th)) and c.get((other, th)):
                cpu = (f"; CPU {c[(other, th)] / c[('slipsense', th)]:.2f}x "
                       f"({c[(other, th)]:.2f} s vs {c[('slipsense', th)]:.2f} s)")
            print(f"threads={th}: {other} / slipsense = {t[(other, th)] / ours:.2f}x "
                  f"({t[(other, th)]:.2f} s vs {ours:.2f} s wall{cpu})")
if ("slipsense", 1) in t and ("slipsense", 2) in t:
    print(f"slipsense 1 thread / 2 threads = {t[('slipsense', 1)] / t[('slipsense', 2)]:.2f}x (wall)")
PYEOF
