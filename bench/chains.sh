#!/usr/bin/env bash
# Issue 19: the generalisation protocols and a holdout at unseen speeds and load, on both sensor
# chains side by side: DC-coupled (MEMS; `--plan paper`) and AC-coupled (IEPE, 0.5 Hz;
# `--plan paper-iepe`), same seed. Writes bench/chains/{dc,ac}/PROTOCOL/ (evaluate's CSVs) and
# prints the table (chains_summary.py).
#
#   bash bench/chains.sh [PROTOCOLS...]    default: loso lolo holdout unseen
#
# holdout: train bench/plans/holdout_train.toml (40/80 km/h, 3000/4500 N), test
# holdout_test.toml (60/100 km/h, 3750 N). unseen: train the paper campaign, test sim/unseen.toml
# (45/90 km/h, 3350 N, a wet belt), simulated on the same chain; run as holdout on both chains
# (`evaluate --protocol unseen` simulates the DC chain only), so its NRMS is pooled over the
# conditions. The az/level sets are run on DC only: AC samples are refused for them.
set -euo pipefail
cd "$(dirname "$0")/.."
protocols=("${@:-loso lolo holdout unseen}")
read -r -a protocols <<<"${protocols[*]}"
cargo build --release -q -p slipsense-cli
bin=target/release/slipsense
out=bench/chains
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
seed=20221024
ac_head=$'[sensor]\ncoupling = "ac"\nhighpass_hz = 0.5\n'
common=(--inputs az --inputs ax,az --inputs ay,az --inputs ax,ay,az --inputs omega
  --inputs az-level/omega2 --inputs ax,az-level/omega2 --inputs features/omega2)
# INPUTS="a b" re-runs only those sets, into PROTOCOL/rerun/ (chains_summary.py prefers them).
sub=""
if [ -n "${INPUTS:-}" ]; then
  common=(); for i in $INPUTS; do common+=(--inputs "$i"); done
  sub=/rerun
fi
echo "CPU: $(lscpu | sed -n 's/^Model name: *//p'), family $(lscpu | sed -n 's/^CPU family: *//p'); commit $(git rev-parse --short HEAD)"
for chain in dc ac; do
  d="$work/$chain"
  mkdir -p "$d"
  if [ "$chain" = dc ]; then paper=paper; head=""; else paper=paper-iepe; head="$ac_head"; fi
  inputs=("${common[@]}")
  [ "$chain" = dc ] && [ -z "$sub" ] && inputs+=(--inputs az/level --inputs ax,az/level)
  sim() { # NAME PLAN-TOML-OR-BUILTIN
    local plan=$2
    if [ -f "$2" ]; then plan="$d/$1.toml"; { printf '%s' "$head"; cat "$2"; } >"$plan"; fi
    $bin simulate --plan "$plan" --seed "$seed" --out "$d/$1" >/dev/null
    $bin preprocess "$d/$1" --features --out "$d/$1.csv" | tail -1 | sed "s/^/$chain $1: /"
  }
  sim paper "$paper"
  for p in "${protocols[@]}"; do
    case $p in
      holdout) sim holdout_train bench/plans/holdout_train.toml; sim holdout_test bench/plans/holdout_test.toml
        args=(--samples "$d/holdout_train.csv" --protocol holdout --test "$d/holdout_test.csv") ;;
      unseen) sim unseen crates/slipsense/src/sim/unseen.toml
        args=(--samples "$d/paper.csv" --protocol holdout --test "$d/unseen.csv") ;;
      *) args=(--samples "$d/paper.csv" --protocol "$p") ;;
    esac
    rm -rf "$out/$chain/$p$sub"
    /usr/bin/time -f "$chain $p: %e s wall, %U s user" $bin evaluate "${args[@]}" "${inputs[@]}" --seed "$seed" --out "$out/$chain/$p$sub" | tail -2
  done
done
python3 bench/chains_summary.py "$out"
