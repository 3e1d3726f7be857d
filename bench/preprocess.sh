#!/usr/bin/env bash
# Pre-processing throughput (issue 2, issue 18 item 5): slipsense against the equivalent
# pandas/npTDMS + scipy + numpy pipeline (bench/preprocess_bench.py), side by side in one run on
# the same recordings.
#
#   bench/preprocess.sh [REPEAT] [PLAN.toml|paper|DIR]
#
# REPEAT: default 3; every figure is the best of REPEAT.
# The campaign: `paper` (the default, 18 runs, 4.1 M raw samples at 10 kHz), a simulation plan
# (e.g. bench/plans/daq20k.toml, simulated as CSV and as TDMS), or a campaign folder as
# `slipsense simulate` writes it (groups `daq` and `rig` in TDMS, the canonical columns in CSV;
# the formats it holds are timed, the others' rows are left out).
#
# 1. builds the release binary and examples/bench_preprocess;
# 2. simulates the plan as CSV and as TDMS into a temp dir (or takes the folder's recordings);
# 3. times, best of REPEAT, wall clock and CPU time (user + sys of the process, all threads):
#    - `slipsense preprocess DIR --out X` end to end (process start to samples file written),
#      for CSV and TDMS, with rayon's default threads and with RAYON_NUM_THREADS=1;
#    - preprocess_bench.py end to end (first read to samples written; imports not counted), for
#      CSV (pandas, pyarrow engine) and TDMS (npTDMS);
#    - compute alone (channels in memory -> samples): bench_preprocess (one thread) and
#      preprocess_bench.py's compute (one thread);
# 4. prints the CPU (lscpu: model name, family, model), raw samples/s for each and the three
#    ratios (TDMS end to end, CSV end to end, compute alone), wall clock and CPU.
# The machine may be shared: run it a few times and look at the spread.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
repeat="${1:-3}"
campaign="${2:-paper}"
# A relative plan or folder is relative to where the script was started, not to the root.
if [ "$campaign" != paper ]; then
  campaign="$(cd "$(dirname "$campaign")" && pwd)/$(basename "$campaign")"
fi
# shellcheck source=bench/venv.sh
source "$here/venv.sh"
cd "$root"
cargo build --release -q -p slipsense-cli --bins
cargo build --release -q -p slipsense --example bench_preprocess
target="${CARGO_TARGET_DIR:-$root/target}"
bin="$target/release/slipsense"
ex="$target/release/examples/bench_preprocess"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
if [ -d "$campaign" ]; then
  # A folder: its recordings as they are, each format in a folder of its own (with the manifest,
  # which names the runs), so that each format is timed alone.
  label="folder $campaign"
  for fmt in csv tdms; do
    files=()
    for f in "$campaign"/*."$fmt"; do
      case "$f" in *.truth.csv) ;; *) [ -e "$f" ] && files+=("$f") ;; esac
    done
    if [ "${#files[@]}" -gt 0 ]; then
      mkdir "$tmp/$fmt"
      ln -s "${files[@]}" "$tmp/$fmt/"
      if [ -e "$campaign/manifest.toml" ]; then
        sed "/^file *=/ s/\\.[A-Za-z0-9]*\"\$/.$fmt\"/" "$campaign/manifest.toml" >"$tmp/$fmt/manifest.toml"
      fi
    fi
  done
else
  if [ "$campaign" = paper ]; then label="paper plan"; else label="plan $campaign"; fi
  "$bin" simulate --plan "$campaign" --format csv --out "$tmp/csv" >/dev/null
  "$bin" simulate --plan "$campaign" --format tdms --out "$tmp/tdms" >/dev/null
fi
cpu="$(lscpu | awk -F: '/^Model name|^CPU family|^Model:/ {gsub(/^ +/, "", $2); printf "%s%s", sep, $2; sep=", "}')"

"$PY" - "$bin" "$ex" "$tmp" "$repeat" "$here/preprocess_bench.py" "$label" "$cpu" <<'EOF'
import json, os, resource, subprocess, sys, time

bin_, ex, tmp, repeat, script = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), sys.argv[5]
label, cpu = sys.argv[6], sys.argv[7]
py = sys.executable
fmts = [f for f in ("csv", "tdms") if os.path.isdir(os.path.join(tmp, f))]


def timed(cmd, env=None):
    """Best of `repeat` runs of cmd: (wall s, cpu s, stdout of the last run)."""
    best_w = best_c = float("inf")
    out = ""
    for _ in range(repeat):
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        p = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True)
        w = time.perf_counter() - t0
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        c = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
        best_w, best_c, out = min(best_w, w), min(best_c, c), p.stdout
    return best_w, best_c, out


one = dict(os.environ, RAYON_NUM_THREADS="1")
res = {}
for fmt in fmts:
    d = os.path.join(tmp, fmt)
    w, c, out = timed([bin_, "preprocess", d, "--out", os.path.join(tmp, "s.csv")])
    res[f"rust_{fmt}_e2e"] = (w, c, out.strip())
    w1, c1, _ = timed([bin_, "preprocess", d, "--out", os.path.join(tmp, "s.csv")], env=one)
    res[f"rust_{fmt}_e2e_1thread"] = (w1, c1, "")
    # The script times itself, best of its own --repeat, in one process.
    p = json.loads(subprocess.run([py, script, d, "--format", fmt, "--repeat", str(repeat)],
                                  check=True, capture_output=True, text=True).stdout)
    res[f"py_{fmt}"] = p
# Compute alone reads CSV where there is CSV, as it always has (its reading is not timed).
rx = json.loads(subprocess.run([ex, os.path.join(tmp, fmts[0]), "--repeat", str(repeat)],
                               check=True, capture_output=True, text=True).stdout)
n = rx["raw_samples"]
assert all(res[f"py_{f}"]["raw_samples"] == n for f in fmts)

def msps(s):
    return n / s / 1e6

print(f"cpu: {cpu}")
print(f"raw samples: {n} ({rx['files']} recordings, {label}); best of {repeat}; "
      f"slipsense: {rx['revolutions']} revolutions, python: {res[f'py_{fmts[0]}']['revolutions']}")
print(f"{'':44s} {'wall s':>8s} {'Msamples/s':>11s} {'cpu s':>8s} {'Msamples/cpu-s':>15s}")
rows = []
if "tdms" in fmts:
    rows += [
        ("slipsense preprocess, TDMS (default threads)", *res["rust_tdms_e2e"][:2]),
        ("slipsense preprocess, TDMS (1 thread)", *res["rust_tdms_e2e_1thread"][:2]),
        ("python npTDMS+scipy, TDMS", res["py_tdms"]["end_to_end_s"], res["py_tdms"]["end_to_end_cpu_s"]),
    ]
if "csv" in fmts:
    rows += [
        ("slipsense preprocess, CSV (default threads)", *res["rust_csv_e2e"][:2]),
        ("slipsense preprocess, CSV (1 thread)", *res["rust_csv_e2e_1thread"][:2]),
        ("python pandas+scipy, CSV", res["py_csv"]["end_to_end_s"], res["py_csv"]["end_to_end_cpu_s"]),
    ]
py0 = res[f"py_{fmts[0]}"]
rows += [
    ("slipsense compute alone (1 thread)", rx["compute_s"], rx["compute_cpu_s"]),
    ("python compute alone", py0["compute_s"], py0["compute_cpu_s"]),
]
for name, w, c in rows:
    print(f"{name:44s} {w:8.3f} {msps(w):11.2f} {c:8.3f} {msps(c):15.2f}")
print(f"slipsense compute alone, {rx['threads']} threads: {rx['compute_parallel_s']:.3f} s wall")
ratios = {}
if "tdms" in fmts:
    ratios["tdms_end_to_end"] = (res["py_tdms"]["end_to_end_s"] / res["rust_tdms_e2e"][0],
                                 res["py_tdms"]["end_to_end_cpu_s"] / res["rust_tdms_e2e"][1], 5.0)
if "csv" in fmts:
    ratios["csv_end_to_end"] = (res["py_csv"]["end_to_end_s"] / res["rust_csv_e2e"][0],
                                res["py_csv"]["end_to_end_cpu_s"] / res["rust_csv_e2e"][1], 1.5)
ratios["compute_alone"] = (py0["compute_s"] / rx["compute_s"], py0["compute_cpu_s"] / rx["compute_cpu_s"], 10.0)
for k, (rw, rc, aim) in ratios.items():
    print(f"ratio {k:16s} wall {rw:6.2f}x   cpu {rc:6.2f}x   (aim >= {aim}x)")
print(json.dumps({"cpu": cpu, "campaign": label, "raw_samples": n,
                  **{k: {"wall": v[0], "cpu": v[1]} for k, v in ratios.items()}}))
EOF
