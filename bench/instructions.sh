#!/usr/bin/env bash
# Instructions per job, counted by callgrind as the difference between two repeat counts (so
# that start-up cancels), and wall time per job:
#   - one Monte Carlo sample of experiments/monte_carlo.toml (the library's sample path);
#   - one sample of a whole `talus study` (its CSV row and row sum included), and a study's
#     fixed cost without figures (bootstrap = 10, as issue #33 measured);
#   - the paper pipeline on the literature atlas, census off (bench/scipy_baseline.py's);
#   - sim #2's 51-step sweep on the literature atlas, its table (the CSV's columns) and its
#     calibration;
#   - the 6-DOF inversion sweep of experiments/spatial.toml (51 steps, every coordinate free).
# Usage: bench/instructions.sh [--quick] [--profiles P1,P2] [REV]. Each profile's rows in turn:
# `release` (Cargo's default optimisation: what `cargo install` and the tests build) and `dist`
# (one codegen unit, fat LTO: published binaries), with the ratio of dist to release. With REV
# (a commit), the same rows for that commit, built in a temporary worktree, and the ratio of
# this tree to it. --quick runs each job a few times on the release profile, for CI: it must
# build and run, nothing is asserted. Without valgrind, wall times only.
set -euo pipefail
cd "$(dirname "$0")/.."
quick=0
if [ "${1:-}" = "--quick" ]; then quick=1; shift; fi
profiles=release,dist
[ $quick = 1 ] && profiles=release
if [ "${1:-}" = "--profiles" ]; then profiles=$2; shift 2; fi
rev=${1:-}
work=$(mktemp -d)
trap 'git worktree remove --force "$work/base" 2>/dev/null || true; rm -rf "$work"' EXIT
if [ $quick = 1 ]; then lo=1; hi=3; slo=2; shi=6; else lo=2; hi=10; slo=20; shi=100; fi
have_valgrind=0
command -v valgrind > /dev/null && have_valgrind=1

# Builds the tree at $1 with profile $2 and prints its talus binary and instructions bench
# binary (this tree's release talus is TALUS_BIN where given: CI's, built by `cargo test --release`).
build() {
    local bench talus=$1/target/$2/talus
    if [ "$1" = "$PWD" ] && [ "$2" = release ] && [ -n "${TALUS_BIN:-}" ]; then
        talus=$TALUS_BIN
    else
        (cd "$1" && cargo build --profile "$2" --locked --quiet --bin talus) >&2
    fi
    bench=$(cd "$1" && cargo bench --profile "$2" --locked --no-run --bench instructions 2>&1 \
        | sed -n 's/.*Executable .*(\(.*\)).*/\1/p' | tail -1)
    echo "$talus" "$1/$bench"
}

# Instructions of a command (callgrind), or 0 without valgrind.
count() {
    if [ $have_valgrind = 1 ]; then
        valgrind --tool=callgrind --callgrind-out-file=/dev/null "$@" 2>&1 > /dev/null \
            | sed -n 's/.*Collected : \([0-9]*\).*/\1/p'
    else
        "$@" > /dev/null
        echo 0
    fi
}

# Seconds of a command.
seconds() {
    local t0 t1
    t0=$(date +%s.%N)
    "$@" > /dev/null
    t1=$(date +%s.%N)
    awk -v a="$t0" -v b="$t1" 'BEGIN { print b - a }'
}

# The rows of one tree (run from inside it: the jobs read experiments/ relatively).
measure() {
    local tree=$1 talus=$2 bench=$3 name
    sed 's/^bootstrap = .*/bootstrap = 10/' "$tree/experiments/monte_carlo.toml" > "$tree/experiments/.bench_mc.toml"
    (
        cd "$tree"
        for job in sample paper sweep table calibration spatial; do
            local a b
            # An older commit's bench may lack a job: its row is left empty.
            "$bench" "$job" 1 > /dev/null 2>&1 || { echo "$job 0 -"; continue; }
            a=$(count "$bench" "$job" $lo)
            b=$(count "$bench" "$job" $hi)
            local t0 t1
            t0=$(seconds "$bench" "$job" $lo)
            t1=$(seconds "$bench" "$job" $hi)
            echo "$job $(( (b - a) / (hi - lo) )) $(awk -v a="$t0" -v b="$t1" -v n=$((hi - lo)) 'BEGIN { print (b - a) / n }')"
        done
        local a b
        a=$(count "$talus" study experiments/.bench_mc.toml --samples $slo --threads 1 --no-figures --out "$work/s1")
        b=$(count "$talus" study experiments/.bench_mc.toml --samples $shi --threads 1 --no-figures --out "$work/s2")
        rm -rf "$work/s1" "$work/s2"
        local per=$(( (b - a) / (shi - slo) ))
        echo "study-sample $per -"
        echo "study-fixed $(( a - slo * per )) -"
    )
    rm -f "$tree/experiments/.bench_mc.toml"
}

if [ -n "$rev" ]; then git worktree add --quiet --detach "$work/base" "$rev"; fi
[ $have_valgrind = 1 ] || echo "(valgrind is not installed: no instruction counts, wall times only)"
first=""
for profile in ${profiles//,/ }; do
    read -r talus bench < <(build "$PWD" "$profile")
    measure "$PWD" "$talus" "$bench" > "$work/now.$profile"
    if [ -n "$rev" ]; then
        read -r btalus bbench < <(build "$work/base" "$profile")
        measure "$work/base" "$btalus" "$bbench" > "$work/base.$profile"
    fi
    echo "profile $profile"
    printf '%-14s %14s %12s' job instructions "wall/job"
    [ -n "$rev" ] && printf ' %14s %9s' "at ${rev:0:10}" ratio
    [ -n "$first" ] && printf ' %9s' "/$first"
    echo
    while read -r job ir t; do
        if [ "$t" = "-" ]; then printf '%-14s %14s %13s' "$job" "$ir" "-"; else
            printf '%-14s %14s %10.1f µs' "$job" "$ir" "$(awk -v t="$t" 'BEGIN { print t * 1e6 }')"; fi
        if [ -n "$rev" ]; then
            base=$(awk -v j="$job" '$1 == j { print $2 }' "$work/base.$profile")
            if [ "${base:-0}" -gt 0 ]; then printf ' %14s %8.3fx' "$base" "$(awk -v a="$ir" -v b="$base" 'BEGIN { print a / b }')"; fi
        fi
        if [ -n "$first" ]; then
            other=$(awk -v j="$job" '$1 == j { print $2 }' "$work/now.$first")
            if [ "${other:-0}" -gt 0 ]; then printf ' %8.3fx' "$(awk -v a="$ir" -v b="$other" 'BEGIN { print a / b }')"; fi
        fi
        echo
    done < "$work/now.$profile"
    if [ -z "$first" ]; then first=$profile; fi
done
