"""`talus import-osim` puts every attachment where OpenSim puts it, on models OpenSim wrote.

A seeded campaign (tests/python/requirements.txt's OpenSim; TALUS_BIN names the talus binary):
each case builds, through OpenSim's own API, a chain ground -> femur -> tibia (-> fibula) ->
talus -> calcn whose joints are drawn from every type the importer reads (weld, pin, slider,
planar, ball, gimbal, universal, free, and custom joints with linear, constant, polynomial and
multiplier functions, the last written into the printed file), with random offset frames and random default coordinate values, and
ligaments (Funk expressions and Blankevoort1991Ligaments) from random points of the tibia or
fibula to random points of the talus or calcaneus. OpenSim prints the model; talus imports it.
The expected attachment is OpenSim's: each point's location in the tibia's frame at the
default state, from findStationLocationInAnotherFrame. The importer's kinematics are its own
code, so the two are independent.
"""
import math
import os
import pathlib
import random
import re
import subprocess
import tomllib

import pytest

opensim = pytest.importorskip("opensim")
# OpenSim logs to opensim.log in the working folder unless told not to.
opensim.Logger.removeFileSink()

REPO = pathlib.Path(__file__).resolve().parents[2]
TALUS = os.environ.get("TALUS_BIN", str(REPO / "target" / "release" / "talus"))
CASES = 300
TOLERANCE_MM = 1e-10
WORST = {"mm": 0.0}
JOINTS = ["WeldJoint", "PinJoint", "SliderJoint", "PlanarJoint", "BallJoint", "GimbalJoint",
          "UniversalJoint", "FreeJoint", "CustomJoint"]
COORDINATES = {"WeldJoint": 0, "PinJoint": 1, "SliderJoint": 1, "PlanarJoint": 3, "BallJoint": 3,
               "GimbalJoint": 3, "UniversalJoint": 2, "FreeJoint": 6}


def vec(rng, scale):
    return opensim.Vec3(*(rng.uniform(-scale, scale) for _ in range(3)))


def unit(rng):
    v = [rng.gauss(0.0, 1.0) for _ in range(3)]
    n = math.sqrt(sum(x * x for x in v))
    return opensim.Vec3(*(x / n for x in v))


def function(rng):
    kind = rng.choice(["linear", "constant", "polynomial"])
    if kind == "linear":
        return opensim.LinearFunction(rng.uniform(-2, 2), rng.uniform(-0.2, 0.2))
    if kind == "constant":
        return opensim.Constant(rng.uniform(-0.3, 0.3))
    return opensim.PolynomialFunction(opensim.Vector([rng.uniform(-1, 1) for _ in range(3)]))


def wrap_in_multipliers(rng, text):
    """Wraps some LinearFunctions of the printed file in MultiplierFunctions (OpenSim's Python
    API crashes building one, so the file is edited; the reference is read from the file)."""
    pattern = re.compile(r'<LinearFunction name="function">(.*?)</LinearFunction>', re.S)

    def wrap(m):
        if rng.random() < 0.5:
            return m.group(0)
        return (f'<MultiplierFunction name="function"><function><LinearFunction>{m.group(1)}'
                f'</LinearFunction></function><scale>{rng.uniform(-2, 2)!r}</scale></MultiplierFunction>')
    return pattern.sub(wrap, text)


def joint(rng, kind, name, parent, child):
    offsets = (parent, vec(rng, 0.05), vec(rng, 1.0), child, vec(rng, 0.05), vec(rng, 1.0))
    if kind != "CustomJoint":
        j = getattr(opensim, kind)(name, *offsets)
    else:
        spatial = opensim.SpatialTransform()
        for axis in range(6):
            t = spatial.updTransformAxis(axis)
            # Rotation axes: independent (random); translations: along random directions.
            t.setAxis(unit(rng))
            if rng.random() < 0.8:
                names = opensim.ArrayStr()
                names.append(f"{name}_q{axis}")
                t.setCoordinateNames(names)
                t.set_function(function(rng))
            else:
                value = rng.uniform(-0.2, 0.2) if axis < 3 else rng.uniform(-0.01, 0.01)
                t.set_function(opensim.Constant(value))
        j = opensim.CustomJoint(name, *offsets, spatial)
    return j


def set_defaults(rng, model):
    """Random default values for every coordinate (a custom joint's exist once finalized)."""
    model.finalizeFromProperties()
    coordinates = model.updCoordinateSet()
    for k in range(coordinates.getSize()):
        c = coordinates.get(k)
        translational = c.getMotionType() == 2
        c.setRangeMin(-10.0)
        c.setRangeMax(10.0)
        c.setDefaultValue(rng.uniform(-0.02, 0.02) if translational else rng.uniform(-1.0, 1.0))


def build(rng, path):
    model = opensim.Model()
    model.setName("campaign")
    bodies = {}
    for name in ["femur", "tibia", "fibula", "talus", "calcn"]:
        bodies[name] = opensim.Body(name, 1.0, opensim.Vec3(0), opensim.Inertia(0.01, 0.01, 0.01))
        model.addBody(bodies[name])
    chain = [("hip", model.getGround(), "femur"), ("knee", "femur", "tibia"), ("fib", "tibia", "fibula"),
             ("ankle", "tibia", "talus"), ("subtalar", "talus", "calcn")]
    for name, parent, child in chain:
        parent = bodies[parent] if isinstance(parent, str) else parent
        model.addJoint(joint(rng, rng.choice(JOINTS), name, parent, bodies[child]))
    ligaments = []
    for k in range(4):
        a_body, b_body = rng.choice(["tibia", "fibula"]), rng.choice(["talus", "calcn"])
        a, b = vec(rng, 0.04), vec(rng, 0.04)
        name = f"L{k}"
        if rng.random() < 0.5:
            f = opensim.ExpressionBasedPointToPointForce(a_body, a, b_body, b, "0.3*(exp(20*max(d-0.03,0)/0.03)-1)")
            f.setName(name)
        else:
            f = opensim.Blankevoort1991Ligament(name, bodies[a_body], a, bodies[b_body], b)
            f.set_linear_stiffness(100.0)
            f.set_transition_strain(0.06)
            f.set_slack_length(0.03)
        model.addForce(f)
        ligaments.append((name, a_body, a, b_body, b))
    set_defaults(rng, model)
    model.finalizeConnections()
    model.printToXML(str(path))
    path.write_text(wrap_in_multipliers(rng, path.read_text()))
    # The reference is the file as OpenSim reads it back.
    model = opensim.Model(str(path))
    state = model.initSystem()
    bodyset = model.getBodySet()
    tibia = bodyset.get("tibia")
    expected = {}
    for name, a_body, a, b_body, b in ligaments:
        pa = bodyset.get(a_body).findStationLocationInAnotherFrame(state, a, tibia)
        pb = bodyset.get(b_body).findStationLocationInAnotherFrame(state, b, tibia)
        expected[name] = ([pa.get(i) * 1000.0 for i in range(3)], [pb.get(i) * 1000.0 for i in range(3)])
    # Each element slack within 10 % of its neutral length: talus reads a slack length as the
    # strain at neutral, and refuses one beyond 50 %.
    text = path.read_text()
    for name, _, _, _, _ in ligaments:
        slack = math.dist(*expected[name]) / 1000.0 * rng.uniform(0.9, 1.1)
        start = text.index(f'name="{name}"')
        end = text.index("Force>" if "Expression" in text[text.rfind("<", 0, start):start] else "Ligament>", start)
        block = text[start:end].replace("<slack_length>0.029999999999999999</slack_length>", f"<slack_length>{slack!r}</slack_length>")
        block = block.replace("max(d-0.03,0)/0.03", f"max(d-{slack!r},0)/{slack!r}")
        text = text[:start] + block + text[end:]
    path.write_text(text)
    return expected


@pytest.mark.parametrize("block", range(6))
def test_imported_attachments_are_where_opensim_puts_them(block, tmp_path):
    opensim.Logger.setLevelString("Error")
    for case in range(block * CASES // 6, (block + 1) * CASES // 6):
        rng = random.Random(1000 + case)
        model = tmp_path / f"case{case}.osim"
        expected = build(rng, model)
        out = tmp_path / f"case{case}.toml"
        run = subprocess.run(
            [TALUS, "import-osim", str(model), "--out", str(out), "--tfs-bodies", "tibia,fibula",
             "--tcs-bodies", "talus,calcn"],
            capture_output=True, text=True)
        assert run.returncode == 0, f"case {case}: {run.stderr}"
        atlas = tomllib.loads(out.read_text())
        for lig in atlas["ligament"]:
            tfs, tcs = expected[lig["name"]]
            for got, want in ((lig["tfs"], tfs), (lig["tcs"], tcs)):
                error = max(abs(g - w) for g, w in zip(got, want))
                WORST["mm"] = max(WORST["mm"], error)
                assert error <= TOLERANCE_MM, f"case {case} {lig['name']}: {got} vs OpenSim {want}"


def test_worst_difference_is_reported():
    print(f"worst attachment difference over {CASES} models: {WORST['mm']:.3e} mm")
