#!/usr/bin/env bash
# The numeric kernels against their portable versions on this CPU (issue 18): the tree core's
# proxy pass (SSE2, AVX2) and partition (AVX2, permutation table), and the ANN's batched gradient
# (AVX2, with its exp). Prints the CPU (cpuid's vendor, family, model, name), the features the
# process dispatched on, and ns per entry with the ratio to the portable version: a ratio above 1
# is a kernel slower than the portable code on this CPU. Not a test: run it on a quiet machine.
#
#   bench/kernels.sh [ROWS] [SECONDS]      (defaults 2218 rows, the paper's samples; 0.5 s each)
#
# SLIPSENSE_PORTABLE=1 bench/kernels.sh shows the dispatch forced portable (the kernels are still
# each timed directly).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
cargo build --release -q -p slipsense --example bench_kernels
target="${CARGO_TARGET_DIR:-$root/target}"
lscpu | grep -E '^(Model name|CPU family|Model):' || true
"$target/release/examples/bench_kernels" --rows "${1:-2218}" --seconds "${2:-0.5}"
