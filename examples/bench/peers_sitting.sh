#!/bin/bash
# One sitting, alternated: ours (bench_steps) and the peers (../shared/peers, or PEERS=DIR),
# the same problems and thread counts, from t = 0; two rounds; the README's table.
cd "$(dirname "$0")/../.."
cargo build --release -p spmhd-examples --example bench_steps || exit 1
B=target/release/examples/bench_steps
out=${OUT:-/dev/stdout}
uptime >> $out
for r in 1 2; do
  $B --only 3d --steps 20 2>&1 | grep -E "^\| 3D|3D Orszag-Tang slab: phases" | sed "s/^/ours3d r$r: /" >> $out
  for t in 1 2; do
    DIFF=0 ${PEERS:-../shared/peers}/run-phantom-ot 64 $t 20 2>&1 | tail -1 | sed "s/^/phantom r$r: /" >> $out
  done
  $B --only 2d --steps 100 2>&1 | grep -E "^\| 2D|2D Orszag-Tang: phases" | sed "s/^/ours2d r$r: /" >> $out
  ${PEERS:-../shared/peers}/run-ndspmhd-ot 200 2>&1 | tail -1 | sed "s/^/ndspmhd r$r: /" >> $out
done
uptime >> $out
