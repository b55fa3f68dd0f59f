"""Load talus's planar model in OpenSim and plot a ligament's force over a moment sweep.

    python examples/opensim_sweep.py [RESULTS_DIR] [LIGAMENT] [--out FIGURE.png]

RESULTS_DIR is a folder written by `talus run` (default results/paper): its fitted.osim is the
planar model, its sim2.csv the sweep (talus's equilibria). At each accepted step the script
sets OpenSim's coordinates to talus's pose (theta = -theta_deg in radians, px, py in m), asks
OpenSim for the ligament's tension, and plots it over the applied moment beside talus's own
force. Needs `pip install opensim matplotlib` (OpenSim's wheel: CPython 3.11, Linux x86_64).
"""
import argparse
import csv
import math
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import opensim  # noqa: E402


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", nargs="?", default="results/paper")
    parser.add_argument("ligament", nargs="?", default="PTT")
    parser.add_argument("--sim", default="sim2")
    parser.add_argument("--out", default="opensim_sweep.png")
    args = parser.parse_args()
    results = pathlib.Path(args.results)

    opensim.Logger.removeFileSink()
    model = opensim.Model(str(results / "fitted.osim"))
    state = model.initSystem()
    coordinates = model.getCoordinateSet()
    element = model.getForceSet().get(args.ligament)
    # Funk and literal laws are ExpressionBasedPointToPointForces, Blankevoort's law OpenSim's own.
    expression = opensim.ExpressionBasedPointToPointForce.safeDownCast(element)
    blankevoort = opensim.Blankevoort1991Ligament.safeDownCast(element)
    tension = expression.getForceMagnitude if expression else blankevoort.getTotalForce

    moments, opensim_forces, talus_forces = [], [], []
    with open(results / f"{args.sim}.csv") as f:
        for row in csv.DictReader(f):
            if row["accepted"] != "true":
                continue
            coordinates.get("theta").setValue(state, -math.radians(float(row["theta_deg"])), False)
            coordinates.get("px").setValue(state, float(row["px_mm"]) / 1000.0, False)
            coordinates.get("py").setValue(state, float(row["py_mm"]) / 1000.0, False)
            model.realizeDynamics(state)
            moments.append(float(row["m_ext_nm"]))
            opensim_forces.append(tension(state))
            talus_forces.append(float(row[f"force_{args.ligament}_n"]))

    worst = max(abs(a - b) for a, b in zip(opensim_forces, talus_forces))
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(moments, talus_forces, color="0.6", linewidth=4, label="talus")
    ax.plot(moments, opensim_forces, color="tab:blue", linestyle="--", label="OpenSim, at talus's poses")
    ax.set_xlabel("external moment [N·m] (dorsiflexion < 0 < plantarflexion)")
    ax.set_ylabel(f"{args.ligament} force [N]")
    ax.set_title(f"{results.name} {args.sim}: largest difference {worst:.1e} N")
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}: {len(moments)} equilibria, largest difference {worst:.3e} N")


if __name__ == "__main__":
    main()
