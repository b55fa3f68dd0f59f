"""Every JSON file talus writes validates against its committed JSON Schema (schemas/), and
every CSV and JSON file carries talus_version and schema_version: JSON files in their first
keys, CSV files in their folder's manifest.json or in their sidecar FILE.csv.json.

Run by .ci/run in a virtual environment with jsonschema and pytest (tests/python/
requirements.txt); TALUS_BIN names the talus binary. The jobs run into temporary folders: the
paper's experiment, a sharded Sobol study with its SALib export and its merge, a Monte Carlo
study, a batch, an identification, calibrate, sweep --out and fit-law --out.
"""
import hashlib
import json
import os
import pathlib
import shutil
import subprocess

import jsonschema
import pytest
from test_salib import PARAMETERS, study_file

REPO = pathlib.Path(__file__).resolve().parents[2]
TALUS = os.environ.get("TALUS_BIN", str(REPO / "target" / "release" / "talus"))
SCHEMAS = {p.name.removesuffix(".schema.json"): json.loads(p.read_text()) for p in (REPO / "schemas").glob("*.json")}
VERSION = next(
    line.split('"')[1] for line in (REPO / "Cargo.toml").read_text().splitlines() if line.startswith("version")
)


def talus(*args, ok=True):
    done = subprocess.run([TALUS, *map(str, args)], capture_output=True, text=True)
    if ok:
        assert done.returncode == 0, done.stderr
    return done


def validate(path, schema):
    """Validates one JSON file against the schema of layout `schema` and checks its stamp."""
    document = json.loads(path.read_text())
    jsonschema.Draft202012Validator(SCHEMAS[schema]).validate(document)
    assert document["talus_version"] == VERSION, path
    version = int(SCHEMAS[schema]["$comment"].split("version ")[1].split(",")[0])
    assert document["schema_version"] == version, path
    return document


def check_job(folder, expect):
    """A job's folder: every JSON and CSV output has a layout in manifest.json, each JSON file
    validates, and `expect` (path: layout) are among them."""
    manifest = validate(folder / "manifest.json", "manifest")
    outputs = {o["path"]: o for o in manifest["outputs"]}
    for path, layout in expect.items():
        assert outputs[path].get("schema") == layout, (folder, path, outputs.get(path))
    for path, entry in outputs.items():
        if path.endswith((".csv", ".json")) and not path.startswith("figures/"):
            assert "schema" in entry and entry["schema_version"] >= 1, (folder, path)
            if path.endswith(".json") and path != "manifest.json":
                validate(folder / path, entry["schema"])
    return outputs


def test_a_run_folder(tmp_path):
    out = tmp_path / "paper"
    talus("run", REPO / "experiments" / "paper.toml", "--out", out, "--no-figures")
    check_job(
        out,
        {
            "fitted.json": "fitted",
            "sim3_fitted.json": "fitted",
            "summary.json": "summary",
            "sim2.csv": "sweep",
            "sim2_parent.csv": "sweep",
            "fitted.csv": "fits",
            "sim3_targets.csv": "targets",
        },
    )


def test_study_folders_shards_merge_and_salib(tmp_path):
    sobol = study_file(tmp_path, "sobol", "samples = 8", PARAMETERS)
    shards = [tmp_path / f"shard{k}" for k in (1, 2)]
    for k, shard in enumerate(shards, 1):
        talus("study", sobol, "--shard", f"{k}/2", "--out", shard)
        check_job(shard, {"samples.csv": "samples", "study.json": "study", "shard.json": "shard"})
    merged = tmp_path / "merged"
    talus("study", "merge", *shards, "--out", merged)
    check_job(merged, {"summary.json": "study-summary", "sobol.csv": "sobol"})
    whole = tmp_path / "whole"
    talus("study", sobol, "--out", whole, "--export-salib")
    check_job(whole, {"salib/problem.json": "salib-problem", "study.json": "study"})
    mc = tmp_path / "mc"
    talus("study", study_file(tmp_path, "monte-carlo", "samples = 12", PARAMETERS), "--out", mc)
    check_job(mc, {"monte_carlo.csv": "monte_carlo"})


def test_a_batch_folder(tmp_path):
    atlases = tmp_path / "atlases"
    atlases.mkdir()
    for name in ("borucka2019.toml", "borucka2019-identified.toml"):
        shutil.copy(REPO / "atlas_geometry" / name, atlases / name)
    out = tmp_path / "batch"
    talus("batch", atlases, "--experiment", REPO / "experiments" / "paper.toml", "--out", out)
    check_job(out, {"batch.csv": "batch", "borucka2019/fitted.json": "fitted", "borucka2019/sim1.csv": "sweep"})


def test_an_identify_folder(tmp_path):
    path = tmp_path / "id.toml"
    path.write_text(
        f"""name = "schema_identify"
experiment = "{REPO / 'experiments' / 'study_base.toml'}"
max_iterations = 3
[[parameter]]
pattern = "PTT.tfs.y"
bound = 3.0
[[target]]
output = "sim2.dorsiflexion_deg"
value = 23.0
"""
    )
    out = tmp_path / "identify"
    talus("identify", path, "--out", out, ok=False)
    check_job(out, {"identify.json": "identify"})


def sidecar(csv, layout):
    """A CSV written outside a job's folder: its sidecar names its layout and its bytes."""
    side = validate(csv.with_name(csv.name + ".json"), "sidecar")
    assert side["schema"] == layout and side["path"] == csv.name
    assert side["sha256"] == hashlib.sha256(csv.read_bytes()).hexdigest()


def test_calibrate_sweep_and_fit_law_files(tmp_path):
    fitted = tmp_path / "model.json"
    talus("calibrate", REPO / "atlas_geometry" / "borucka2019.toml", "--out", fitted)
    validate(fitted, "fitted")
    sidecar(tmp_path / "model.csv", "fits")
    sidecar(tmp_path / "model_targets.csv", "targets")
    sweep = tmp_path / "sweep.csv"
    talus("sweep", fitted, "--from", -5, "--to", 5, "--out", sweep)
    sidecar(sweep, "sweep")
    data = tmp_path / "ligament.csv"
    data.write_text("strain,force_n\n" + "".join(f"{e},{2.0 * (2.718281828 ** (30 * e) - 1):.6f}\n" for e in (0.01, 0.02, 0.03, 0.04, 0.05)))
    report = tmp_path / "fit.json"
    talus("fit-law", data, "--out", report)
    validate(report, "fit-law")


@pytest.mark.parametrize("name", sorted(SCHEMAS))
def test_each_schema_is_a_valid_draft_2020_12_schema(name):
    jsonschema.Draft202012Validator.check_schema(SCHEMAS[name])
