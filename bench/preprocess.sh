#!/usr/bin/env bash
# Pre-processing throughput (issue 2): slipsense against the equivalent pandas/npTDMS + scipy +
# numpy pipeline (bench/preprocess_bench.py), side by side in one run on the same recordings.
#
#   bench/preprocess.sh [REPEAT]        (default 3; every figure is the best of REPEAT)
#
# 1. builds the release binary and examples/bench_preprocess;
# 2. simulates the paper plan (18 runs, 4.1 M raw samples) as CSV and as TDMS into a temp dir;
# 3. times, best of REPEAT, wall clock and CPU time (user + sys of the process, all threads):
#    - `slipsense preprocess DIR --out X` end to end (process start to samples file written),
#      for CSV and TDMS, with rayon's default threads and with RAYON_NUM_THREADS=1;
#    - preprocess_bench.py end to end (first read to samples written; imports not counted), for
#      CSV (pandas, pyarrow engine) and TDMS (npTDMS);
#    - compute alone (channels in memory -> samples): bench_preprocess (one thread) and
#      preprocess_bench.py's compute (one thread);
# 4. prints raw samples/s for each and the three ratios (TDMS end to end, CSV end to end,
#    compute alone), wall clock and CPU.
# The machine may be shared: run it a few times and look at the spread.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
repeat="${1:-3}"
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
"$bin" simulate --plan paper --format csv --out "$tmp/csv" >/dev/null
"$bin" simulate --plan paper --format tdms --out "$tmp/tdms" >/dev/null

"$PY" - "$bin" "$ex" "$tmp" "$repeat" "$here/preprocess_bench.py" <<'EOF'
import json, os, resource, subprocess, sys, time

bin_, ex, tmp, repeat, script = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), sys.argv[5]
py = sys.executable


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
for fmt in ("csv", "tdms"):
    d = os.path.join(tmp, fmt)
    w, c, out = timed([bin_, "preprocess", d, "--out", os.path.join(tmp, "s.csv")])
    res[f"rust_{fmt}_e2e"] = (w, c, out.strip())
    w1, c1, _ = timed([bin_, "preprocess", d, "--out", os.path.join(tmp, "s.csv")], env=one)
    res[f"rust_{fmt}_e2e_1thread"] = (w1, c1, "")
    # The script times itself, best of its own --repeat, in one process.
    p = json.loads(subprocess.run([py, script, d, "--format", fmt, "--repeat", str(repeat)],
                                  check=True, capture_output=True, text=True).stdout)
    res[f"py_{fmt}"] = p
rx = json.loads(subprocess.run([ex, os.path.join(tmp, "csv"), "--repeat", str(repeat)],
                               check=True, capture_output=True, text=True).stdout)
n = rx["raw_samples"]
assert all(res[f"py_{f}"]["raw_samples"] == n for f in ("csv", "tdms"))

def msps(s):
    return n / s / 1e6

print(f"raw samples: {n} ({rx['files']} recordings, paper plan); best of {repeat}; "
      f"slipsense: {rx['revolutions']} revolutions, python: {res['py_csv']['revolutions']}")
print(f"{'':44s} {'wall s':>8s} {'Msamples/s':>11s} {'cpu s':>8s} {'Msamples/cpu-s':>15s}")
rows = [
    ("slipsense preprocess, TDMS (default threads)", *res["rust_tdms_e2e"][:2]),
    ("slipsense preprocess, TDMS (1 thread)", *res["rust_tdms_e2e_1thread"][:2]),
    ("python npTDMS+scipy, TDMS", res["py_tdms"]["end_to_end_s"], res["py_tdms"]["end_to_end_cpu_s"]),
    ("slipsense preprocess, CSV (default threads)", *res["rust_csv_e2e"][:2]),
    ("slipsense preprocess, CSV (1 thread)", *res["rust_csv_e2e_1thread"][:2]),
    ("python pandas+scipy, CSV", res["py_csv"]["end_to_end_s"], res["py_csv"]["end_to_end_cpu_s"]),
    ("slipsense compute alone (1 thread)", rx["compute_s"], rx["compute_cpu_s"]),
    ("python compute alone", res["py_csv"]["compute_s"], res["py_csv"]["compute_cpu_s"]),
]
for name, w, c in rows:
    print(f"{name:44s} {w:8.3f} {msps(w):11.2f} {c:8.3f} {msps(c):15.2f}")
print(f"slipsense compute alone, {rx['threads']} threads: {rx['compute_parallel_s']:.3f} s wall")
ratios = {
    "tdms_end_to_end": (res["py_tdms"]["end_to_end_s"] / res["rust_tdms_e2e"][0],
                        res["py_tdms"]["end_to_end_cpu_s"] / res["rust_tdms_e2e"][1], 5.0),
    "csv_end_to_end": (res["py_csv"]["end_to_end_s"] / res["rust_csv_e2e"][0],
                       res["py_csv"]["end_to_end_cpu_s"] / res["rust_csv_e2e"][1], 1.5),
    "compute_alone": (res["py_csv"]["compute_s"] / rx["compute_s"],
                      res["py_csv"]["compute_cpu_s"] / rx["compute_cpu_s"], 10.0),
}
for k, (rw, rc, aim) in ratios.items():
    print(f"ratio {k:16s} wall {rw:6.2f}x   cpu {rc:6.2f}x   (aim >= {aim}x)")
print(json.dumps({k: {"wall": v[0], "cpu": v[1]} for k, v in ratios.items()}))
EOF
