"""The anatomical plausibility talus reports (summary.json's `plausibility`) against a computation
written here from the atlas TOML, the sweep CSV and the priors TOML alone: each ligament's 3D
length at neutral and at the ends of sim2 (its TCS attachment turned by -theta about z and moved
by (px, py), z kept), the z-scores and the in-vivo signs; on the committed results/paper and on a
fresh run of the paper's experiment on the MAP atlas."""

import json
import math
import os
import subprocess
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

REPO = Path(__file__).resolve().parents[2]
TALUS = os.environ["TALUS_BIN"]


def independent(atlas_path, sweep_csv, priors_path):
    atlas = tomllib.loads(Path(atlas_path).read_text())
    priors = tomllib.loads(Path(priors_path).read_text())
    rows = pd.read_csv(sweep_csv)
    ligaments = {l["name"]: (np.array(l["tfs"]), np.array(l["tcs"])) for l in atlas["ligament"]}

    def length(name, row):
        a, b = ligaments[name]
        if row is None:
            return float(np.linalg.norm(b - a))
        th = -math.radians(row["theta_deg"])  # the CSV's angle is the paper's: plantarflexion positive
        c, s = math.cos(th), math.sin(th)
        moved = np.array([c * b[0] - s * b[1] + row["px_mm"], s * b[0] + c * b[1] + row["py_mm"], b[2]])
        return float(np.linalg.norm(moved - a))

    lengths = {p["ligament"]: (length(p["ligament"], None) - p["mean_mm"]) / p["sd_mm"] for p in priors["length"]}
    ends = {"dorsi": rows.iloc[0], "plantar": rows.iloc[-1]}
    changes = {}
    for p in priors["length_change"]:
        change = length(p["ligament"], ends[p["end"]]) / length(p["ligament"], None) - 1
        changes[(p["ligament"], p["end"])] = (change, (change - p["mean"]) / p["sd"], change * p["mean"] > 0)
    return lengths, changes


def check(summary_json, atlas_path, sweep_csv):
    reported = json.loads(Path(summary_json).read_text())["plausibility"]
    lengths, changes = independent(atlas_path, sweep_csv, REPO / "data" / "anatomy_priors.toml")
    assert reported["simulation"] == "sim2"
    for l in reported["lengths"]:
        assert l["z"] == pytest.approx(lengths[l["ligament"]], rel=1e-12, abs=1e-12), l
    for c in reported["changes"]:
        change, z, sign = changes[(c["ligament"], c["end"])]
        # The CSV holds the pose to 17 digits; the lengths differ from talus's by rounding only.
        assert c["change"] == pytest.approx(change, abs=1e-12), c
        assert c["z"] == pytest.approx(z, abs=1e-10) and c["sign_as_in_vivo"] == sign, c
    worst = max([abs(z) for z in lengths.values()] + [abs(z) for _, z, _ in changes.values()])
    assert reported["worst_abs_z"] == pytest.approx(worst, abs=1e-10)
    return reported


def test_the_committed_default_atlas_is_plausible_as_recomputed_here():
    paper = REPO / "results" / "paper"
    reported = check(paper / "summary.json", REPO / "atlas_geometry" / "borucka2019-plausible.toml", paper / "sim2.csv")
    assert reported["worst_abs_z"] <= 2 and reported["signs_as_in_vivo"] is True


def test_the_map_atlas_fails_the_signs_as_recomputed_here(tmp_path):
    map_atlas = REPO / "atlas_geometry" / "borucka2019-map.toml"
    experiment = (REPO / "experiments" / "paper.toml").read_text().replace(
        '"../atlas_geometry/borucka2019-plausible.toml"', json.dumps(str(map_atlas))
    )
    (tmp_path / "paper.toml").write_text(experiment)
    subprocess.run([TALUS, "run", tmp_path / "paper.toml", "--out", tmp_path / "out", "--no-figures"], check=True, capture_output=True)
    reported = check(tmp_path / "out" / "summary.json", map_atlas, tmp_path / "out" / "sim2.csv")
    cf = next(c for c in reported["changes"] if c["ligament"] == "CF" and c["end"] == "plantar")
    assert cf["change"] > 0 and reported["signs_as_in_vivo"] is False
