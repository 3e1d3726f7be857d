#!/usr/bin/env bash
# Issue 20, Deliver 3: the generalisation protocols on the calibrated paper campaign, on both
# sensor chains: `--plan paper-mems` (DC, a MEMS sensor) and `--plan paper` (AC, IEPE), same
# seed, rig and tire. `unseen` runs as `evaluate --protocol unseen`, which simulates its runs on
# the training campaign's chain, tire and rig (the plan its samples record). Writes
# bench/protocols/calibrated/{dc,ac}/PROTOCOL/ and prints the table (chains_summary.py).
#
#   bash bench/protocols_calibrated.sh [PROTOCOLS...]    default: loso lolo loro unseen
set -euo pipefail
cd "$(dirname "$0")/.."
protocols=("${@:-loso lolo loro unseen}")
read -r -a protocols <<<"${protocols[*]}"
cargo build --release -q -p slipsense-cli
bin=target/release/slipsense
out=bench/protocols/calibrated
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
seed=20221024
common=(--inputs az --inputs ax,az --inputs ay,az --inputs ax,ay,az --inputs omega
  --inputs az-level/omega2 --inputs ax,az-level/omega2 --inputs features/omega2)
echo "CPU: $(lscpu | sed -n 's/^Model name: *//p'), family $(lscpu | sed -n 's/^CPU family: *//p'); commit $(git rev-parse --short HEAD)"
for chain in dc ac; do
  if [ "$chain" = dc ]; then plan=paper-mems; else plan=paper; fi
  # not az/level and ax,az/level: on the calibrated DC campaign too, the torsional limit cycle
  # beyond the force peak moves some revolutions' away level outside 0.5-1.5x Omega^2 r_l, and
  # the /level sets refuse them (a DS3 revolution at 30 km/h reads 19.1 g against 11.2 g)
  inputs=("${common[@]}")
  $bin simulate --plan "$plan" --seed "$seed" --out "$work/$chain" >/dev/null
  $bin preprocess "$work/$chain" --features --out "$work/$chain.csv" | tail -1 | sed "s/^/$chain: /"
  for p in "${protocols[@]}"; do
    rm -rf "$out/$chain/$p"
    /usr/bin/time -f "$chain $p: %e s wall, %U s user" $bin evaluate --samples "$work/$chain.csv" --protocol "$p" \
      "${inputs[@]}" --seed "$seed" --out "$out/$chain/$p" | tail -2
  done
done
python3 bench/chains_summary.py "$out"
