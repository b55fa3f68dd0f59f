#!/usr/bin/env bash
# Peak resident memory of a Monte Carlo study (experiments/monte_carlo.toml, 2 threads, no
# figures) at 10^4, 10^5 and 10^6 samples, and the size of its samples.csv. A study keeps in
# memory only its rows' outputs; samples.csv streams to disk.
# Usage: bench/memory.sh [--quick] (--quick: 10^2 and 10^3 samples, for CI; nothing asserted).
set -euo pipefail
cd "$(dirname "$0")/.."
sizes="10000 100000 1000000"
if [ "${1:-}" = "--quick" ]; then sizes="100 1000"; fi
# TALUS_BIN: a talus binary built already (CI's, from `cargo test --release`).
talus=${TALUS_BIN:-}
if [ -z "$talus" ]; then cargo build --release --locked --quiet --bin talus; talus=./target/release/talus; fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
printf '%10s %14s %14s %10s\n' samples "peak RSS [MB]" "samples.csv" seconds
for n in $sizes; do
    python3 - "$talus" "$n" "$work/out$n" <<'PY'
import resource, subprocess, sys, time, os
talus, n, out = sys.argv[1:4]
t = time.time()
subprocess.run([talus, "study", "experiments/monte_carlo.toml", "--samples", n, "--threads", "2",
                "--no-figures", "--out", out], check=True, stdout=subprocess.DEVNULL)
seconds = time.time() - t
peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024  # KiB on Linux
size = os.path.getsize(os.path.join(out, "samples.csv"))
print(f"{n:>10} {peak:>14.1f} {size / 1e6:>11.1f} MB {seconds:>10.1f}")
PY
    rm -rf "$work/out$n"
done
