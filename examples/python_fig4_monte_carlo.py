"""The paper's Fig. 4 and a Monte Carlo histogram, from Python with talus and matplotlib.

Fig. 4 of Borucka & Ciszkiewicz (2019): the angular displacement versus the external moment in
simulation #1 (+-0.2 N*m, 51 steps), on the bundled atlas. Then a Monte Carlo study
(experiments/monte_carlo.toml: every attachment coordinate perturbed by N(0, 1 mm)) and the
histogram of simulation #2's plantarflexion range.

    python examples/python_fig4_monte_carlo.py [--samples N] [--out DIR]

Writes DIR/fig4.png and DIR/monte_carlo_plantarflexion.png (default DIR: ./talus_example/) and
the study's folder DIR/monte_carlo/.
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import talus  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def fig4(out: Path) -> Path:
    atlas = talus.Atlas.from_toml(REPO / "atlas_geometry" / "borucka2019-map.toml")
    calibration = atlas.calibrate()
    table = talus.sweep(calibration, talus.steps(-0.2, 0.2, 51))
    accepted = table[table["accepted"]]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(accepted["m_ext_nm"], accepted["theta_deg"], "o-", ms=3)
    ax.axhline(0, color="0.7", lw=0.8)
    ax.axvline(0, color="0.7", lw=0.8)
    ax.set_xlabel("$M_{ext}$ [N·m]   (− dorsiflexion, + plantarflexion)")
    ax.set_ylabel("Δθ [deg]")
    dorsi, plantar = accepted["theta_deg"].min(), accepted["theta_deg"].max()
    ax.set_title(f"Fig. 4: simulation #1 ({dorsi:.2f} to {plantar:.2f} deg)")
    fig.tight_layout()
    path = out / "fig4.png"
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path


def monte_carlo(out: Path, samples: int) -> Path:
    result = talus.study(REPO / "experiments" / "monte_carlo.toml", samples=samples, out=out / "monte_carlo", force=True)
    ok = result.samples[result.samples["status"] == "ok"]
    values = ok["sim2.plantarflexion_deg"].to_numpy()
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.hist(values, bins=40, color="tab:blue", alpha=0.8)
    ax.axvline(np.median(values), color="k", lw=1, label=f"median {np.median(values):.2f} deg")
    ax.set_xlabel("simulation #2 plantarflexion at +5 N·m [deg]")
    ax.set_ylabel("samples")
    ax.set_title(f"Monte Carlo, σ = 1 mm on 36 coordinates ({len(ok)} of {len(result.samples)} samples ok)")
    ax.legend()
    fig.tight_layout()
    path = out / "monte_carlo_plantarflexion.png"
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=2000)
    parser.add_argument("--out", type=Path, default=Path("talus_example"))
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    print("wrote", fig4(args.out))
    print("wrote", monte_carlo(args.out, args.samples))


if __name__ == "__main__":
    main()
