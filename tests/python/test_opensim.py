"""OpenSim computes talus's forces at talus's equilibria, from the models talus exports.

Run by .ci/run in a virtual environment with opensim, numpy and pytest
(tests/python/requirements.txt); TALUS_BIN names the talus binary. For five cases (the two
bundled atlases and a seeded perturbation of the literature atlas under Funk's law, the
literature atlas under the literal law, and under Blankevoort's with stiffness of its own),
`talus run` writes the paper's three simulations and their OpenSim models (fitted.osim, sim3_fitted.osim, and the 3D models).
OpenSim loads each model and, at every accepted equilibrium of sim1.csv, sim2.csv and sim3.csv,
is set to talus's pose; then:
- each ligament's tension (OpenSim's own evaluation of the element) equals talus's force;
- the summed contact force equals talus's;
- the generalized forces of all elements (OpenSim's inverse dynamics at rest, no gravity)
  balance the applied moment: theta carries -M [N*m], px and py nothing, each to 1e-9 of the
  sum of the elements' separate magnitudes on that coordinate.
The 3D models are checked the same way against targets.csv under the four displacements, and
at every 6-DOF equilibrium of experiments/spatial.toml and sprain.toml (the FreeJoint set to the
spatial CSV's pose): the generalized forces of the elements balance the applied couple and force.
"""
import csv
import json
import math
import os
import pathlib
import random
import subprocess
import sys
import tomllib

import pytest

opensim = pytest.importorskip("opensim")
# OpenSim logs to opensim.log in the working folder unless told not to.
opensim.Logger.removeFileSink()

REPO = pathlib.Path(__file__).resolve().parents[2]
TALUS = os.environ.get("TALUS_BIN", str(REPO / "target" / "release" / "talus"))
TOLERANCE = 1e-9
# Below this force [N], a difference is judged absolutely: a ligament at slack to within the
# rounding of the pose (printed in degrees and mm, read in rad and m) carries ~1e-17 N in one
# program and 0 in the other. It is the equilibrium's own acceptance tolerance.
FLOOR_N = 1e-10
# Worst differences over every check, printed at the end (`pytest -s`) for the closing note.
WORST = {}
COUNT = {"equilibria": 0, "3D target points": 0, "not accepted, skipped": 0, "literal ligaments at the jump, skipped": 0,
         "balances at a literal jump, skipped": 0}


def note(case, key, value):
    """Keeps the worst value of `key`, over all cases and for `case`."""
    for k in (key, f"{key} [{case}]"):
        WORST[k] = max(WORST.get(k, 0.0), value)


def toml_value(v):
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return repr(float(v))


def write_atlas(atlas, path):
    lines = ["[meta]"] + [f"{k} = {toml_value(v)}" for k, v in atlas["meta"].items()]
    for table in ("ligament", "contact"):
        for entry in atlas.get(table, []):
            lines += ["", f"[[{table}]]"] + [f"{k} = {toml_value(v)}" for k, v in entry.items()]
    path.write_text("\n".join(lines) + "\n")


def perturbed_atlas(tmp):
    """The literature atlas with every attachment moved by N(0, 0.5 mm), seed 2019."""
    atlas = tomllib.loads((REPO / "atlas_geometry" / "borucka2019.toml").read_text())
    rng = random.Random(2019)
    for lig in atlas["ligament"]:
        for key in ("tfs", "tcs"):
            lig[key] = [x + rng.gauss(0.0, 0.5) for x in lig[key]]
    atlas["meta"]["name"] = "borucka2019-perturbed"
    path = tmp / "perturbed.toml"
    write_atlas(atlas, path)
    return path


def blankevoort_atlas(tmp):
    """The literature atlas with Blankevoort stiffness, k = A = 1500 N and eps_l = B = 0.03 (its
    A, B are Funk's, which as k and eps_l would be a ligament too soft to hold any load)."""
    atlas = tomllib.loads((REPO / "atlas_geometry" / "borucka2019.toml").read_text())
    for lig in atlas["ligament"]:
        lig["A"], lig["B"] = 1500.0, 0.03
    atlas["meta"]["name"] = "borucka2019-blankevoort"
    path = tmp / "blankevoort.toml"
    write_atlas(atlas, path)
    return path


# (atlas, law): both bundled atlases and a perturbed one under Funk's law, and the literature
# atlas under the literal law (ExpressionBasedPointToPointForce) and Blankevoort's (OpenSim's
# Blankevoort1991Ligament).
CASES = [("borucka2019-identified.toml", "funk"), ("borucka2019.toml", "funk"), ("perturbed", "funk"),
         ("borucka2019.toml", "literal"), ("blankevoort", "blankevoort")]


@pytest.fixture(scope="module", params=CASES, ids=lambda c: f"{c[0]}-{c[1]}")
def results(request, tmp_path_factory):
    atlas_name, law = request.param
    tmp = tmp_path_factory.mktemp("osim")
    made = {"perturbed": perturbed_atlas, "blankevoort": blankevoort_atlas}
    atlas = made[atlas_name](tmp) if atlas_name in made else REPO / "atlas_geometry" / atlas_name
    text = (REPO / "experiments" / "paper.toml").read_text()
    for old, new in [('atlas = "../atlas_geometry/borucka2019-plausible.toml"', f'atlas = "{atlas}"'),
                     ('law = "funk"', f'law = "{law}"')]:
        assert old in text
        text = text.replace(old, new)
    experiment = tmp / "paper.toml"
    experiment.write_text(text)
    out = tmp / "run"
    # A step that is not accepted makes the run exit non-zero after writing everything; the
    # checks below use the accepted ones.
    subprocess.run([TALUS, "run", str(experiment), "--out", str(out), "--no-figures"], capture_output=True)
    assert (out / "summary.json").exists(), f"talus run failed on {request.param}"
    return f"{atlas_name} {law}", out


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


class Model:
    """An exported model loaded in OpenSim, at rest, without gravity."""

    def __init__(self, path):
        self.model = opensim.Model(str(path))
        self.state = self.model.initSystem()
        self.coordinates = self.model.getCoordinateSet()
        self.forces = self.model.getForceSet()
        self.solver = opensim.InverseDynamicsSolver(self.model)

    def set(self, values):
        for name, v in values.items():
            self.coordinates.get(name).setValue(self.state, v, False)
        self.model.assemble(self.state)
        self.model.realizeDynamics(self.state)

    def element(self, name):
        return opensim.ExpressionBasedPointToPointForce.safeDownCast(self.forces.get(name))

    def tension(self, name):
        """OpenSim's tension of the element: an expression's magnitude, or a Blankevoort
        ligament's total force."""
        element = self.element(name)
        if element is not None:
            return element.getForceMagnitude(self.state)
        ligament = opensim.Blankevoort1991Ligament.safeDownCast(self.forces.get(name))
        return ligament.getTotalForce(self.state)

    def direction(self, name):
        """Unit vector from the element's TFS point to its TCS point, in ground."""
        e = self.element(name)
        if e is not None:
            bodies = self.model.getBodySet()
            a = bodies.get(e.getBody1Name()).findStationLocationInGround(self.state, e.getPoint1())
            b = bodies.get(e.getBody2Name()).findStationLocationInGround(self.state, e.getPoint2())
        else:
            points = opensim.Blankevoort1991Ligament.safeDownCast(self.forces.get(name)).getGeometryPath().getPathPointSet()
            a, b = (points.get(k).getLocationInGround(self.state) for k in (0, 1))
        d = [b.get(k) - a.get(k) for k in range(3)]
        n = math.sqrt(sum(x * x for x in d))
        return [x / n for x in d]

    def generalized(self, only=None):
        """Generalized forces the elements apply (all, or only the named one)."""
        if only is not None:
            for k in range(self.forces.getSize()):
                f = self.forces.get(k)
                f.setAppliesForce(self.state, f.getName() == only)
        self.model.realizeDynamics(self.state)
        tau = self.solver.solve(self.state, opensim.Vector(self.state.getNU(), 0.0))
        if only is not None:
            for k in range(self.forces.getSize()):
                self.forces.get(k).setAppliesForce(self.state, True)
            self.model.realizeDynamics(self.state)
        # Inverse dynamics returns what must be applied to hold the pose: minus the elements'.
        return [-tau.get(k) for k in range(tau.size())]


def relative(a, b):
    scale = max(abs(a), abs(b))
    return 0.0 if scale == 0.0 else abs(a - b) / scale


def agree(a, b):
    """Equal to TOLERANCE relative, or to FLOOR_N where both forces are below it."""
    return abs(a - b) <= max(TOLERANCE * max(abs(a), abs(b)), FLOOR_N)


@pytest.mark.parametrize("sim", ["sim1", "sim2", "sim3"])
def test_opensim_reproduces_the_planar_equilibria(results, sim):
    name, out = results
    prefix = "sim3_" if sim == "sim3" else ""
    fitted = json.loads((out / f"{prefix}fitted.json").read_text())
    ligaments = [l["name"] for l in fitted["atlas"]["ligament"]]
    contacts = [c["name"] for c in fitted["atlas"].get("contact", [])]
    model = Model(out / f"{prefix}fitted.osim")
    accepted = [r for r in rows(out / f"{sim}.csv") if r["accepted"] == "true"]
    assert len(accepted) >= 40, f"{name} {sim}: only {len(accepted)} accepted steps"
    COUNT["not accepted, skipped"] += 51 - len(accepted)
    for r in accepted:
        m_ext = float(r["m_ext_nm"])
        model.set({
            "theta": -math.radians(float(r["theta_deg"])),
            "px": float(r["px_mm"]) / 1000.0,
            "py": float(r["py_mm"]) / 1000.0,
        })
        where = f"{name} {sim} M = {m_ext} N*m"
        COUNT["equilibria"] += 1
        at_jump = False
        for lig in ligaments:
            talus_force, opensim_force = float(r[f"force_{lig}_n"]), model.tension(lig)
            if "literal" in name and abs(float(r[f"strain_{lig}"])) < 1e-12:
                # The literal law jumps from 0 to A/e at slack: a ligament exactly at slack (the
                # unloaded neutral pose) is 0 or A/e by the last bit of its length.
                COUNT["literal ligaments at the jump, skipped"] += 1
                at_jump = True
                continue
            if max(talus_force, opensim_force) >= FLOOR_N:
                note(name, "tension, relative (forces >= 1e-10 N)", relative(talus_force, opensim_force))
            note(name, "tension, absolute [N]", abs(talus_force - opensim_force))
            assert agree(talus_force, opensim_force), f"{where}: {lig} {talus_force} vs {opensim_force}"
        total = [0.0, 0.0]
        for c in contacts:
            f, d = model.tension(c), model.direction(c)
            total = [total[0] + f * d[0], total[1] + f * d[1]]
        talus_contact, opensim_contact = float(r["contact_force_n"]), math.hypot(*total)
        note(name, "contact, relative", relative(talus_contact, opensim_contact))
        assert agree(talus_contact, opensim_contact), f"{where}: contact {talus_contact} vs {opensim_contact}"
        if at_jump:
            # OpenSim's sum then holds that A/e: the balance at this pose is not comparable.
            COUNT["balances at a literal jump, skipped"] += 1
            continue
        q = model.generalized()
        parts = [model.generalized(only=e) for e in ligaments + contacts]
        # Applied: the elements' generalized forces plus the external moment -M on theta.
        # The floor is talus's acceptance tolerance, 1e-10 N and N*mm: at the unloaded neutral
        # pose every element is slack or nearly so, and the sums are ~1e-18.
        for k, (coordinate, floor) in enumerate([("theta", 1e-13), ("px", FLOOR_N), ("py", FLOOR_N)]):
            applied = -m_ext if k == 0 else 0.0
            scale = sum(abs(p[k]) for p in parts) + abs(applied)
            imbalance = abs(q[k] + applied)
            if scale > 1e3 * floor:
                note(name, "balance, relative to the elements' sum", imbalance / scale)
            note(name, f"balance, absolute, {coordinate}", imbalance)
            assert imbalance <= max(TOLERANCE * scale, floor), f"{where}: {coordinate} {q[k]} + {applied}, scale {scale}"


def test_opensim_reproduces_the_3d_targets(results):
    name, out = results
    for prefix in ["", "sim3_"]:
        model = Model(out / f"{prefix}fitted_3d.osim")
        for r in rows(out / f"{prefix}targets.csv"):
            model.set({"tx": float(r["dx_mm"]) / 1000.0, "ty": float(r["dy_mm"]) / 1000.0, "tz": float(r["dz_mm"]) / 1000.0})
            lig = r["ligament"]
            COUNT["3D target points"] += 1
            force = model.tension(lig)
            sagittal = force * math.hypot(*model.direction(lig)[:2])
            note(name, "3D force, relative", relative(float(r["force_3d_n"]), force))
            note(name, "3D sagittal force, relative", relative(float(r["force_3d_sag_n"]), sagittal))
            assert agree(float(r["force_3d_n"]), force), f"{name} {lig} {r}"
            assert agree(float(r["force_3d_sag_n"]), sagittal), f"{name} {lig} {r}"


def test_the_example_script_plots_a_ligament_over_the_sweep(tmp_path):
    out = tmp_path / "sweep.png"
    run = subprocess.run(
        [sys.executable, str(REPO / "examples" / "opensim_sweep.py"), str(REPO / "results" / "paper"), "PTT", "--out", str(out)],
        capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert "51 equilibria" in run.stdout and out.stat().st_size > 10_000


def euler_xyz(qw, qx, qy, qz):
    """Body-fixed X-Y-Z angles (OpenSim's FreeJoint rx, ry, rz) of a unit quaternion:
    R = Rx(a) Ry(b) Rz(c), so R02 = sin b, R12 = -sin a cos b, R22 = cos a cos b, R01 = -cos b sin c,
    R00 = cos b cos c."""
    n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    w, x, y, z = qw / n, qx / n, qy / n, qz / n
    r00, r01, r02 = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
    r12, r22 = 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)
    return math.atan2(-r12, r22), math.asin(max(-1.0, min(1.0, r02))), math.atan2(-r01, r00)


@pytest.fixture(scope="module")
def spatial_runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("spatial")
    for name in ("spatial", "sprain"):
        subprocess.run([TALUS, "run", f"experiments/{name}.toml", "--out", str(tmp / name), "--no-figures"],
                       capture_output=True, cwd=REPO, check=True)
    return tmp


def test_opensim_balances_the_spatial_equilibria(spatial_runs):
    """OpenSim's inverse dynamics of the 3D export (TCS on a FreeJoint), set to every accepted
    6-DOF equilibrium of experiments/spatial.toml and sprain.toml (cut ligaments switched off),
    balances talus's applied load: the couple on rx, ry, rz (the FreeJoint's speeds are the
    angular velocity in the TFS frame, its generalized forces moments about the TCS origin, where
    the force acts) and the force on tx, ty, tz, each to 1e-9 of the sum of the elements' separate
    magnitudes on that coordinate. The pose goes in as body-fixed X-Y-Z angles of the CSV's
    quaternion."""
    model = Model(spatial_runs / "spatial" / "fitted_3d.osim")
    names = [model.forces.get(k).getName() for k in range(model.forces.getSize())]
    checked = 0
    for run in ("spatial", "sprain"):
        summary = json.loads((spatial_runs / run / "spatial" / "summary.json").read_text())
        for case in summary["cases"]:
            active = [n for n in names if n not in case["cut"]]
            for r in rows(spatial_runs / run / "spatial" / f"{case['name']}.csv"):
                assert r["accepted"] == "true", f"{case['name']} {r['prescribed_nm']}"
                a, b, c = euler_xyz(*(float(r[k]) for k in ("qw", "qx", "qy", "qz")))
                model.set({"rx": a, "ry": b, "rz": c, "tx": float(r["tx_mm"]) / 1000.0,
                           "ty": float(r["ty_mm"]) / 1000.0, "tz": float(r["tz_mm"]) / 1000.0})
                parts = [model.generalized(only=e) for e in active]
                couple = [float(r[f"m_{k}_nm"]) for k in "xyz"]
                force = [float(r[f"f_{k}_n"]) for k in "xyz"]
                # The FreeJoint's speeds are the angular velocity in the parent (TFS) frame and the
                # velocity of the TCS origin: the load's generalized forces are the couple (the
                # force acts at the TCS origin, with no moment about it) and the force.
                applied = couple + force
                where = f"{case['name']} at {r['prescribed_nm']} N*m"
                for k, coordinate in enumerate(["rx", "ry", "rz", "tx", "ty", "tz"]):
                    total = sum(p[k] for p in parts)
                    scale = sum(abs(p[k]) for p in parts) + abs(applied[k])
                    imbalance = abs(total + applied[k])
                    if scale > 1e-6:
                        note("spatial", "6-DOF balance, relative to the elements' sum", imbalance / scale)
                    floor = 1e-13 if k < 3 else FLOOR_N
                    assert imbalance <= max(TOLERANCE * scale, floor), f"{where}: {coordinate} {total} + {applied[k]}, scale {scale}"
                checked += 1
    COUNT["6-DOF equilibria"] = checked
    assert checked == 3 * 51 + 12 * 41



def test_worst_differences_are_reported():
    """Runs last (pytest keeps file order): prints the worst differences for the record."""
    for key, value in sorted(WORST.items()):
        print(f"worst {key}: {value:.3e}")
    for key, value in COUNT.items():
        print(f"checked {key}: {value}")
