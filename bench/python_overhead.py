#!/usr/bin/env python3
"""The overhead of ``talus.sweep`` from Python over the library's own 51-step sweep, measured in
one process as ratios (the machine's speed cancels out).

Two baselines, both ``talus._talus.sweep_seconds`` (timed inside Rust, no Python object made):
the library's sweep_loads alone (what ``cargo bench --bench pipeline`` times as "one 51-step
sweep"), and the same call as ``talus.sweep`` from Rust: sweep_loads and its table (the sweep
CSV's columns). Against them, in interleaved rounds: the compiled call alone (sweep, table and
NumPy arrays), the DataFrame's assembly alone, and ``talus.sweep`` whole. Each figure is the
median over rounds of the fastest of 30 calls.

Then the batched call, ``talus.sweeps`` of ``--batch`` sweeps (1 000 by default) on one thread,
against the same sweeps and tables from Rust (baseline 2, summed): the per-sweep cost of one
call that returns one long DataFrame.

    python bench/python_overhead.py [--rounds N] [--steps N] [--batch N]
"""

import argparse
import statistics
import timeit
from pathlib import Path

import talus
from talus import _talus

REPO = Path(__file__).resolve().parents[1]


def fastest(call, repeat=30):
    return min(timeit.repeat(call, number=1, repeat=repeat))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=25)
    parser.add_argument("--steps", type=int, default=51)
    parser.add_argument("--batch", type=int, default=1000)
    args = parser.parse_args()
    calibration = talus.Atlas.from_toml(REPO / "atlas_geometry" / "borucka2019-map.toml").calibrate()
    loads = talus.steps(-5, 5, args.steps)
    def compiled_sweep():
        # talus.sweep's compiled call as it makes it: moments about plantarflexion, no force.
        return _talus.sweep(calibration._inner, loads, "loads", False, (None, None, None, None, 0.0))

    table = compiled_sweep()
    rows = []
    for _ in range(args.rounds):
        alone = min(_talus.sweep_seconds(calibration._inner, list(loads), 30, False))
        same = min(_talus.sweep_seconds(calibration._inner, list(loads), 30, True))
        compiled = fastest(compiled_sweep)
        frame = fastest(lambda: talus._frame(table))
        whole = fastest(lambda: talus.sweep(calibration, loads))
        rows.append((alone, same, compiled, frame, whole))
    median = [statistics.median(r[i] for r in rows) for i in range(5)]
    over = [statistics.median(r[4] / r[i] for r in rows) for i in (0, 1)]
    print(f"{args.steps}-step sweep (-5 .. 5 N*m) on the MAP atlas, median of {args.rounds} rounds:")
    print(f"  library sweep alone (baseline 1)                {median[0] * 1e6:8.1f} us")
    print(f"  library sweep + table (baseline 2: the same     {median[1] * 1e6:8.1f} us")
    print("    call as talus.sweep, from Rust)")
    print(f"  compiled call: sweep + table + NumPy arrays     {median[2] * 1e6:8.1f} us")
    print(f"  DataFrame assembly from the arrays              {median[3] * 1e6:8.1f} us")
    print(f"  talus.sweep, whole                              {median[4] * 1e6:8.1f} us")
    print(f"  talus.sweep / baseline 1                        {over[0]:8.3f}  (overhead {100 * (over[0] - 1):.0f} %)")
    print(f"  talus.sweep / baseline 2                        {over[1]:8.3f}  (overhead {100 * (over[1] - 1):.0f} %)")

    # The batched call: n sweeps in one call on one thread, against n of baseline 2 from Rust.
    n, batched = args.batch, []
    many = [calibration] * n
    for _ in range(max(5, args.rounds // 2)):
        rust = sum(_talus.sweep_seconds(calibration._inner, list(loads), n, True))
        whole = min(timeit.repeat(lambda: talus.sweeps(many, loads, threads=1), number=1, repeat=3))
        batched.append((rust, whole))
    rust = statistics.median(r for r, _ in batched)
    whole = statistics.median(w for _, w in batched)
    ratio = statistics.median(w / r for r, w in batched)
    print(f"{n} sweeps in one talus.sweeps call (threads=1), median of {len(batched)} rounds:")
    print(f"  the same sweeps + tables from Rust              {rust * 1e3:8.1f} ms ({rust / n * 1e6:.1f} us a sweep)")
    print(f"  talus.sweeps, one DataFrame of {n * args.steps} rows       {whole * 1e3:8.1f} ms ({whole / n * 1e6:.1f} us a sweep)")
    print(f"  talus.sweeps / Rust                             {ratio:8.3f}  (overhead {100 * (ratio - 1):.0f} %)")


if __name__ == "__main__":
    main()
