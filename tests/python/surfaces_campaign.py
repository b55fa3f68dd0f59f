"""The bad-input campaign over the surfaces the toolkit and laxity issues added: promote (every
kind of folder onto every kind of target, with and without --force), spatial-only, planar-only
and mixed experiments through every job, the trade-off's weights, anatomy priors and spatial
loads. Each case states, independently of talus, whether it must succeed and which files must
survive it; its outcome is classed:

- ``panic``: the process panicked (exit 101, or "panicked" on stderr);
- ``lost``: a file that had to survive changed or vanished;
- ``silent``: a case that must be refused exited 0;
- ``unclear``: a refusal that does not start ``error:`` or names none of what it was told to;
- ``failed``: a case that must succeed did not;
- ``good``: everything else.

``python tests/python/surfaces_campaign.py [TALUS_BIN]`` prints the counts per class (to measure
another build); tests/python/test_surfaces_campaign.py asserts that only ``good`` occurs.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
ATLAS = REPO / "atlas_geometry" / "borucka2019.toml"
PLAUSIBLE = REPO / "atlas_geometry" / "borucka2019-plausible.toml"


@dataclass
class Case:
    """One command in a prepared folder."""

    name: str
    args: list[str]
    ok: bool  # whether it must succeed
    named: list[str] = field(default_factory=list)  # texts a refusal must contain (any one)
    keep: list[str] = field(default_factory=list)  # files that must survive byte for byte
    setup: list[list[str]] = field(default_factory=list)  # talus commands run first
    files: dict[str, str] = field(default_factory=dict)  # files written first
    edits: list[tuple[str, str, str]] = field(default_factory=list)  # (file, old, new) after setup


QUICK_ID = f"""name = "quick"
description = "one coordinate fitted to one number"
experiment = "{REPO / 'experiments' / 'paper.toml'}"
atlas = "atlas.toml"
starts = 1
max_iterations = MAXIT

[[parameter]]
pattern = "ATT.tfs.x"
bound = 1.0

[[target]]
output = "sim2.plantarflexion_deg"
value = 35.0
"""

SPATIAL_BLOCK = """
[[spatial]]
name = "inversion"
axis = "inversion"
from_nm = -2.0
to_nm = 2.0
steps = 9
"""

SPATIAL_ONLY = f"""name = "spatial_only"
description = "inversion in 6 DOF"
atlas = "{PLAUSIBLE}"
""" + SPATIAL_BLOCK

PLANAR_ONLY = f"""name = "planar_only"
description = "sim2"
atlas = "{PLAUSIBLE}"

[[simulation]]
name = "sim2"
from_nm = -5.0
to_nm = 5.0
steps = 11
"""

MIXED = PLANAR_ONLY.replace('name = "planar_only"', 'name = "mixed"') + SPATIAL_BLOCK


def promote_cases() -> list[Case]:
    """Every kind of identification folder onto every kind of target, with and without --force."""
    id_files = {"id.toml": QUICK_ID.replace("MAXIT", "30"), "notes.toml": "# my notes\nn = 3\n",
                "paper.toml": (REPO / "experiments" / "paper.toml").read_text(), "pinned.toml": PLAUSIBLE.read_text()}
    folders = {
        "converged": ([["identify", "id.toml", "--out", "id"]], [], True),
        "unconverged": ([["identify", "id2.toml", "--out", "id"]], [], False),
        "edited_atlas": ([["identify", "id.toml", "--out", "id"]], [("id/identified_atlas.toml", "A = 0.2868", "A = 0.3")], False),
        "changed_input": ([["identify", "id.toml", "--out", "id"]], [("atlas.toml", "E = 10.0", "E = 11.0")], False),
        "run_folder": ([["run", str(REPO / "experiments" / "paper.toml"), "--out", "id", "--no-figures"]], [], False),
        "missing": ([], [], False),
    }
    targets = {
        "new": ("new.toml", True),
        "again": ("promoted.toml", True),  # an earlier promotion's atlas
        "notes": ("notes.toml", False),
        "experiment": ("paper.toml", False),
        "input": ("atlas.toml", False),
        "identify_json": ("id/identify.json", False),
        "own_manifest": ("id/manifest.json", False),
        "pinned": ("pinned.toml", False),
        "case_variant": ("Promoted.toml", False),
        "run_file": ("run/sim1.csv", False),
    }
    # Files no promotion may replace whatever its flags: the identification's own and its inputs.
    never = {"input", "identify_json", "own_manifest"}
    cases = []
    for fname, (setup, edits, valid) in folders.items():
        for tname, (target, allowed) in targets.items():
            for force in (False, True):
                setup_all = [["run", str(REPO / "experiments" / "paper.toml"), "--out", "run", "--no-figures"]] + setup
                if tname in ("again", "case_variant") and valid:
                    setup_all = setup_all + [["promote", "id", "--to", "promoted.toml"]]
                ok = valid and (allowed or (force and tname not in never))
                keep = [] if ok else [t for t, _ in targets.values() if t not in ("new.toml", "Promoted.toml")]
                if ok:  # what the promotion may not touch, whatever it writes
                    keep = ["atlas.toml", "id.toml", "id/identify.json", "id/manifest.json"] + (
                        [] if force else ["notes.toml", "paper.toml", "pinned.toml", "run/sim1.csv"])
                    keep = [k for k in keep if k != target]
                files = dict(id_files, **{"id2.toml": QUICK_ID.replace("MAXIT", "1")})
                cases.append(Case(
                    f"promote {fname} -> {tname}{' --force' if force else ''}",
                    ["promote", "id", "--to", target] + (["--force"] if force else []),
                    ok, named=[target, "id/", "manifest.json", "identify.json", "atlas.toml"], keep=keep,
                    setup=setup_all, files=files, edits=edits,
                ))
    return cases


def every_job_cases() -> list[Case]:
    """A spatial-only, a planar-only and a mixed experiment through every job."""
    cases = []
    for kind, text in (("spatial", SPATIAL_ONLY), ("planar", PLANAR_ONLY), ("mixed", MIXED)):
        files = {"exp.toml": text, "subjects/s1.toml": ATLAS.read_text(), "subjects/s2.toml": PLAUSIBLE.read_text()}
        output = "spatial.inversion.inversion_deg_at.1" if kind == "spatial" else "sim2.plantarflexion_deg"
        files["study.toml"] = (f'name = "st"\ndescription = "oat"\nexperiment = "exp.toml"\nmethod = "one-at-a-time"\n'
                               f'outputs = ["{output}"]\n[[parameter]]\npattern = "ATT.tfs.x"\nscale = 1.0\n')
        files["mc.toml"] = files["study.toml"].replace('"one-at-a-time"', '"monte-carlo"\nsamples = 8\nseed = 1\nbootstrap = 10')
        files["id.toml"] = (f'name = "i"\ndescription = "one"\nexperiment = "exp.toml"\nstarts = 1\nmax_iterations = 20\n'
                            f'[[parameter]]\npattern = "ATT.tfs.x"\nbound = 1.0\n[[target]]\noutput = "{output}"\nvalue = 9.0\n')
        run = ["run", "exp.toml", "--out", "run", "--no-figures"]
        cases += [
            Case(f"run {kind}", run, True, files=files),
            Case(f"plot {kind}", ["plot", "run"], True, files=files, setup=[run]),
            Case(f"study oat {kind}", ["study", "study.toml", "--out", "st", "--no-figures"], True, files=files),
            Case(f"study mc {kind}", ["study", "mc.toml", "--out", "mc"], True, files=files),
            Case(f"batch {kind}", ["batch", "subjects", "--experiment", "exp.toml", "--out", "b"], True, files=files),
            Case(f"identify {kind}", ["identify", "id.toml", "--out", "i"], True, files=files),
        ]
    return cases


def weight_cases() -> list[Case]:
    """The trade-off's weights: duplicates by value, empty, negative, non-finite."""
    files = {"id.toml": QUICK_ID.replace("MAXIT", "20") + '[anatomy]\nsimulation = "sim2"\nweight = 0.1\n',
             "atlas.toml": ATLAS.read_text()}
    cases = [Case("tradeoff 0,0.5", ["tradeoff", "id.toml", "--weights", "0,0.5", "--out", "t"], True, files=files)]
    for weights in ("0.1,0.10", "0,-0", "1e-1,0.1", "", "-1", "nan", "inf", "0,0.1,0.1000", "1e999"):
        cases.append(Case(f"tradeoff --weights {weights!r}", ["tradeoff", "id.toml", "--weights", weights, "--out", "t"],
                          False, named=["weight", weights or "empty"], files=files))
    return cases


def priors_cases() -> list[Case]:
    """Anatomy priors files with a ligament the atlas lacks, a zero SD, a malformed table."""
    priors = (REPO / "data" / "anatomy_priors.toml").read_text()
    first = priors.split('ligament = "', 1)[1].split('"', 1)[0]
    bad = {
        "unknown_ligament": priors.replace(f'ligament = "{first}"', 'ligament = "XYZ"', 1),
        "sd_zero": priors.replace("sd_mm = ", "sd_mm = 0.0 #", 1),
        "malformed": priors[: len(priors) // 3] + "\n[[length\n",
        "empty": "",
    }
    cases = []
    for name, text in bad.items():
        files = {"id.toml": QUICK_ID.replace("MAXIT", "20") + '[anatomy]\nsimulation = "sim2"\nweight = 0.1\npriors = "p.toml"\n',
                 "atlas.toml": ATLAS.read_text(), "p.toml": text}
        cases.append(Case(f"priors {name}", ["identify", "id.toml", "--out", "i"], False, named=["p.toml"], files=files))
    return cases


def load_cases() -> list[Case]:
    """Spatial loads: held angles, DOF, axes, forces, points."""
    base = SPATIAL_ONLY.replace("from_nm = -2.0\nto_nm = 2.0\nsteps = 9\n", "")
    good = [("drawer", 'axis = "anterior-drawer"\nfrom_n = 0.0\nto_n = 150.0\nsteps = 7\n'),
            ("pf_held", 'from_nm = -2.0\nto_nm = 2.0\nsteps = 5\nplantarflexion_deg = [0.0, 10.0]\n')]
    bad = [("pf_duplicate", 'from_nm = -2.0\nto_nm = 2.0\nsteps = 5\nplantarflexion_deg = [0.0, -0.0]\n', "plantarflexion_deg"),
           ("planar_out_of_plane", 'from_nm = -2.0\nto_nm = 2.0\nsteps = 5\ndof = "planar"\n', "dof"),
           ("force_in_nm", 'axis = "anterior-drawer"\nfrom_nm = 0.0\nto_nm = 5.0\nsteps = 5\n', "from_nm"),
           ("steps_zero", 'from_nm = -2.0\nto_nm = 2.0\nsteps = 0\n', "steps"),
           ("nan_load", 'from_nm = nan\nto_nm = 2.0\nsteps = 5\n', "from_nm"),
           ("unknown_cut", 'from_nm = -2.0\nto_nm = 2.0\nsteps = 5\nsections = [["ACL"]]\n', "ACL")]
    cases = []
    for name, extra in good:
        text = base.replace('axis = "inversion"\n', "" if "axis" in extra else 'axis = "inversion"\n') + extra
        cases.append(Case(f"spatial load {name}", ["run", "exp.toml", "--out", "r", "--no-figures"], True, files={"exp.toml": text}))
    for name, extra, named in bad:
        text = base.replace('axis = "inversion"\n', "" if "axis" in extra else 'axis = "inversion"\n') + extra
        cases.append(Case(f"spatial load {name}", ["run", "exp.toml", "--out", "r", "--no-figures"], False,
                          named=[named], files={"exp.toml": text}))
    return cases


def all_cases() -> list[Case]:
    return promote_cases() + every_job_cases() + weight_cases() + priors_cases() + load_cases()


def digest(path: Path) -> str | None:
    return hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else None


def run_case(case: Case, talus: str) -> tuple[str, str]:
    """The case's class and what it printed."""
    with tempfile.TemporaryDirectory(prefix="talus-surface-") as tmp:
        root = Path(tmp)
        shutil.copy(ATLAS, root / "atlas.toml")
        for name, text in case.files.items():
            (root / name).parent.mkdir(parents=True, exist_ok=True)
            (root / name).write_text(text)
        for args in case.setup:
            subprocess.run([talus, *args], cwd=root, capture_output=True, text=True, timeout=120)
        for file, old, new in case.edits:
            path = root / file
            if path.is_file():
                path.write_text(path.read_text().replace(old, new))
        before = {k: digest(root / k) for k in case.keep}
        done = subprocess.run([talus, *case.args], cwd=root, capture_output=True, text=True, timeout=120)
        err = done.stderr
        if done.returncode == 101 or "panicked" in err:
            return "panic", err
        if any(h is not None and digest(root / k) != h for k, h in before.items()):
            return "lost", err
        if case.ok:
            return ("good" if done.returncode == 0 else "failed"), err
        if done.returncode == 0:
            return "silent", done.stdout
        if not err.startswith("error:") or not any(n in err for n in case.named):
            return "unclear", err
        return "good", err


def campaign(talus: str) -> dict[str, list[str]]:
    classes: dict[str, list[str]] = {}
    for case in all_cases():
        outcome, text = run_case(case, talus)
        classes.setdefault(outcome, []).append(f"{case.name}: {text.strip().splitlines()[0] if text.strip() else ''}")
    return classes


if __name__ == "__main__":
    binary = sys.argv[1] if len(sys.argv) > 1 else os.environ.get("TALUS_BIN", str(REPO / "target" / "release" / "talus"))
    result = campaign(binary)
    total = sum(len(v) for v in result.values())
    print(f"{total} cases: " + ", ".join(f"{k} {len(v)}" for k, v in sorted(result.items())))
    for k, v in sorted(result.items()):
        if k != "good":
            for line in v:
                print(f"  {k}: {line}")
