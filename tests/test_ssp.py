"""The SSP 1.0 package target/fmu/QzsIsolator.ssp (written by ./build-fmu through
scripts/make-ssp): its layout, the SSP 1.0 schemas, the connectors (every input,
parameter and output of the FMU on the component; the inputs and outputs again on the
system, connected to the component's), OMSimulator's vendor annotation, the parameter
sets against the FMU's own model description, and the sets run through the SSP
importers: fmpy.ssp.simulate_ssp (also driven through the system's a_base input),
libcosim's SSP loader (libcosimpy), and OMSimulator's command line where it is
installed, against direct runs of the FMU with the same start values. Also how fmpy's
SSP rows are stamped (one communication step early), and paper case 1 through
libcosim, by its own slave API and by the SSP: x_max 0.7035 m.
"""

from __future__ import annotations

import csv
import hashlib
import math
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

from qzs import fmu as H

SETS = ["PaperCase2", "PaperCase1", "LinearReference"]  # SystemStructure.ssd's first
OVERRIDES = {
    "PaperCase2": {},
    "PaperCase1": dict(H.CASE1_START_VALUES),  # friction_model=1, x0=0, b0=2805.57
    "LinearReference": {"spring_model": 3},
}
# The variants docs/ssp.md lists: file, system name, the one set it binds, layout.
# "ssp": the system exposes the FMU's inputs and outputs, connected to the component's;
# "libcosim": no system connectors and no connections (libcosim's parser needs that).
VARIANTS = [
    ("SystemStructure.ssd", "QzsIsolator", "PaperCase2", "ssp"),
    ("PaperCase1.ssd", "QzsIsolator_PaperCase1", "PaperCase1", "ssp"),
    ("LinearReference.ssd", "QzsIsolator_LinearReference", "LinearReference", "ssp"),
    ("PaperCase2_libcosim.ssd", "QzsIsolator_PaperCase2_libcosim", "PaperCase2", "libcosim"),
    ("PaperCase1_libcosim.ssd", "QzsIsolator_PaperCase1_libcosim", "PaperCase1", "libcosim"),
    ("LinearReference_libcosim.ssd", "QzsIsolator_LinearReference_libcosim",
     "LinearReference", "libcosim"),
]
COMPONENT = "isolator"
STOP = 2.0
# simulate_ssp advances time by adding step_size: 2**-10 s lands on 2 s exactly (1e-3 s
# would take a 2001st step to 2.001 s).
H_SSP = 2.0 ** -10
N_SSP = 2048
# What the comparisons read at 2 s. The running extremes and the integrator do not
# depend on the communication grid, so the importers' results are bit-identical to a
# direct run; the tolerance is 1e-9 (m, J), the measured difference 0.
COMPARED = ["x_max", "x_min", "E_dissipated"]
TOL = 1e-9
CASE1_X_MAX = 0.7035  # m, paper case 1 (x_max 0.703 m, eq. 4) to 4 digits
NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    # OMSimulator's namespace, as its own SSDs and schema/oms.xsd spell it.
    "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd",
}
NS_SSD = "{%s}" % NS["ssd"]
NS_SSV = "{%s}" % NS["ssv"]
# git blob ids of schema/*.xsd at modelica/ssp-standard's tag v1.0.1 (`git ls-tree
# v1.0.1 schema/`): the SSP 1.0 schemas that the validation below uses.
SSP_1_0_1_SCHEMAS = {
    "SystemStructureCommon.xsd": "1be36a5ec56672eaca82036faf97697e5609787a",
    "SystemStructureDescription.xsd": "caca078720d22ed057a35aea9a442cadd12073a6",
    "SystemStructureParameterMapping.xsd": "f2c3447de1adc28fb8ae0210e3d43536fdd9a784",
    "SystemStructureParameterValues.xsd": "6c34bd895135b8a978ea602350bc6247275376d5",
    "SystemStructureSignalDictionary.xsd": "b03b05fbc7d752bc2e2a6d9e7c0e3c56c86c0722",
}


def schema_dir():
    import fmpy.ssp

    return Path(fmpy.ssp.__file__).parent / "schema"


def schema(name):
    return etree.XMLSchema(file=str(schema_dir() / name))


@pytest.fixture(scope="session")
def ssp_file():
    path = H.fmu_path().with_suffix(".ssp")
    if not path.exists():
        pytest.fail(f"{path} not found: ./build-fmu writes it next to the FMU")
    return path


@pytest.fixture(scope="session")
def ssp_dir(ssp_file, tmp_path_factory):
    d = tmp_path_factory.mktemp("ssp")
    with zipfile.ZipFile(ssp_file) as z:
        z.extractall(d)
    return d


@pytest.fixture(scope="session")
def parameters():
    """The FMU's parameters: name -> fmpy ScalarVariable."""
    return {v.name: v for v in H.model_description().modelVariables if v.causality == "parameter"}


def fmu_connectors():
    """What the component must declare: (name, kind, ssc type, unit) for every input,
    parameter and output of the FMU, in the model description's order. An Enumeration
    is an Integer connector (an fmi2Integer; libcosim panics on ssc:Enumeration)."""
    return [(v.name, v.causality, "Integer" if v.type == "Enumeration" else v.type,
             v.unit if v.type == "Real" else None)
            for v in H.model_description().modelVariables
            if v.causality in ("input", "parameter", "output")]


def connectors_of(element):
    return [(c.get("name"), c.get("kind"), etree.QName(c[0]).localname, c[0].get("unit"))
            for c in element.findall("ssd:Connectors/ssd:Connector", NS)]


def read_set(ssp_dir, name):
    """The parameters of resources/<name>.ssv: name -> (SSV type, value text)."""
    root = etree.parse(str(ssp_dir / "resources" / f"{name}.ssv")).getroot()
    out = {}
    for p in root.iter(f"{NS_SSV}Parameter"):
        (typed,) = list(p)
        out[p.get("name")] = (etree.QName(typed).localname, typed.get("value"))
    return out


def typed_value(ssv_type, text):
    if ssv_type == "Real":
        return float(text)
    if ssv_type == "Integer":
        return int(text)
    if ssv_type == "Boolean":
        return text in ("true", "1")
    return text


def direct(name, cache={}):
    """Direct fmpy run of the FMU with the set's start values (1 ms output grid)."""
    if name not in cache:
        res = H.simulate(OVERRIDES[name], stop_time=STOP, output_interval=1e-3, output=COMPARED)
        assert res["time"][-1] == STOP
        cache[name] = {k: float(res[k][-1]) for k in COMPARED}
    return cache[name]


def assert_same(got, want, label):
    for k in COMPARED:
        assert abs(got[k] - want[k]) <= TOL, f"{label}: {k} {got[k]!r} vs direct {want[k]!r}"


# --- the package --------------------------------------------------------------------

def test_archive_layout(ssp_file):
    with zipfile.ZipFile(ssp_file) as z:
        infos = z.infolist()
        names = [i.filename for i in infos]
        assert names[0] == "SystemStructure.ssd"
        assert set(names) == {*(v[0] for v in VARIANTS), "resources/QzsIsolator.fmu",
                              *(f"resources/{s}.ssv" for s in SETS)}
        for i in infos:
            assert i.date_time == (1980, 1, 1, 0, 0, 0), i.filename
            assert i.external_attr >> 16 == 0o644, i.filename
        # The FMU inside is the one ./build-fmu wrote, byte for byte.
        assert z.read("resources/QzsIsolator.fmu") == H.fmu_path().read_bytes()


def test_the_schemas_are_the_standards():
    """The schemas the validation uses (fmpy's copies) are byte for byte the SSP 1.0.1
    ones of modelica/ssp-standard: a different fmpy would not silently change them."""
    for name, blob in SSP_1_0_1_SCHEMAS.items():
        data = (schema_dir() / name).read_bytes()
        assert hashlib.sha1(b"blob %d\0" % len(data) + data).hexdigest() == blob, name


def test_schemas(ssp_dir):
    """Every SSD and SSV of the package is valid SSP 1.0. The vendor annotations'
    content is processContents="lax" in ssc:Annotation: it is checked below."""
    ssd_schema = schema("SystemStructureDescription.xsd")
    ssv_schema = schema("SystemStructureParameterValues.xsd")
    ssds = sorted(ssp_dir.glob("*.ssd"))
    ssvs = sorted((ssp_dir / "resources").glob("*.ssv"))
    assert len(ssds) == len(VARIANTS) and len(ssvs) == len(SETS)
    for path, s in [(p, ssd_schema) for p in ssds] + [(p, ssv_schema) for p in ssvs]:
        doc = etree.parse(str(path))
        assert s.validate(doc), f"{path.name}: {s.error_log}"


@pytest.mark.parametrize("variant", VARIANTS, ids=[v[0] for v in VARIANTS])
def test_component_connectors(ssp_dir, variant):
    """The component declares every input, parameter and output of the FMU as a
    connector of the same kind, type and unit: the inputs a_base and F_ext (SPEC), the
    25 outputs, and all parameters, where a tool binds and connects them. Every unit
    used is defined in the SSD with the FMU's base unit."""
    file, _, _, _ = variant
    root = etree.parse(str(ssp_dir / file)).getroot()
    (comp,) = root.iterfind("ssd:System/ssd:Elements/ssd:Component", NS)
    assert comp.get("name") == COMPONENT and comp.get("source") == "resources/QzsIsolator.fmu"
    got = connectors_of(comp)
    assert got == fmu_connectors()
    kinds = [kind for _, kind, _, _ in got]
    assert [n for n, kind, _, _ in got if kind == "input"] == ["a_base", "F_ext"]
    assert kinds.count("output") == 25
    assert kinds.count("parameter") == len([v for v in H.model_description().modelVariables
                                            if v.causality == "parameter"])
    for name in ("a_base", "F_ext", "m", "x_max"):  # SPEC: m/s^2, N, kg, m
        assert dict((n, u) for n, _, _, u in got)[name] == {
            "a_base": "m/s2", "F_ext": "N", "m": "kg", "x_max": "m"}[name], name
    md_units = {u.name: u.baseUnit for u in H.model_description().unitDefinitions}
    ssd_units = {u.get("name"): dict(u.find("ssc:BaseUnit", NS).attrib)
                 for u in root.iterfind("ssd:Units/ssc:Unit", NS)}
    used = {u for _, _, _, u in got if u}
    assert set(ssd_units) == used
    for name in used:
        want = {k: str(getattr(md_units[name], k)) for k in ("kg", "m", "s", "A", "K", "mol",
                                                              "cd", "rad")
                if getattr(md_units[name], k)}
        assert {k: v for k, v in ssd_units[name].items() if k not in ("factor", "offset")} == want


@pytest.mark.parametrize("variant", VARIANTS, ids=[v[0] for v in VARIANTS])
def test_system_structure(ssp_dir, variant):
    """The SSP layout: the system exposes the FMU's inputs and outputs as connectors of
    its own (kind, type, unit as the component's), each input connected to the
    component's, each output from it (SSP 1.0 5.3.4: no startElement / endElement means
    the system itself), so that a tool drives the isolator through the system. The
    libcosim layout has neither. Each SSD binds exactly one set, its own, on the
    component: SSP 1.0 section 5.3.3 gives a later binding priority (OMSimulator applies
    the last, libcosim the first), so a second one would make the package ambiguous.
    Each system has its own name (OMSimulator's variant API refuses repeated ones)."""
    file, name, own, layout = variant
    root = etree.parse(str(ssp_dir / file)).getroot()
    system = root.find("ssd:System", NS)
    assert root.get("name") == name and system.get("name") == name
    sources = [b.get("source") for b in root.iter(f"{NS_SSD}ParameterBinding")]
    assert sources == [f"resources/{own}.ssv"]
    assert system.find("ssd:ParameterBindings", NS) is None
    connections = [(c.get("startElement"), c.get("startConnector"), c.get("endElement"),
                    c.get("endConnector"))
                   for c in system.iterfind("ssd:Connections/ssd:Connection", NS)]
    if layout == "libcosim":
        assert system.find("ssd:Connectors", NS) is None
        assert connections == []
        return
    exposed = [c for c in fmu_connectors() if c[1] in ("input", "output")]
    assert connectors_of(system) == exposed
    assert sorted(connections, key=str) == sorted(
        [(None, n, COMPONENT, n) if kind == "input" else (COMPONENT, n, None, n)
         for n, kind, _, _ in exposed], key=str)
    # Every component input has exactly one source (fmpy, and any master, needs it).
    ends = [(e, c) for _, _, e, c in connections if e == COMPONENT]
    assert sorted(ends) == sorted((COMPONENT, n) for n, k, _, _ in exposed if k == "input")


def test_system_names_differ(ssp_dir):
    names = [etree.parse(str(ssp_dir / v[0])).getroot().get("name") for v in VARIANTS]
    assert len(set(names)) == len(names)


@pytest.mark.parametrize("variant", VARIANTS, ids=[v[0] for v in VARIANTS])
def test_omsimulator_annotation(ssp_dir, variant):
    """OMSimulator's own simulation settings, as it writes them: on the system an
    ssc:Annotation type="org.openmodelica" holding oms:Annotations /
    oms:SimulationInformation / oms:FixedStepMaster (description "oms-ma", stepSize,
    relativeTolerance): without one OMSimulator cannot add the system. Step and
    tolerance are the FMU's DefaultExperiment's. On the DefaultExperiment its first
    ssc:Annotation (the only one OMSimulator reads) names the result file; libcosim's
    algorithm (the OSP annotation) follows, at the same step."""
    file, name, _, _ = variant
    md = H.model_description()
    step, tolerance = float(md.defaultExperiment.stepSize), float(md.defaultExperiment.tolerance)
    root = etree.parse(str(ssp_dir / file)).getroot()
    system = root.find("ssd:System", NS)
    assert etree.QName(system[-1]).localname == "Annotations"
    (annotation,) = system.findall("ssd:Annotations/ssc:Annotation", NS)
    assert annotation.get("type") == "org.openmodelica"
    (oms,) = list(annotation)
    assert oms.tag == "{%s}Annotations" % NS["oms"]
    (info,) = list(oms)
    assert info.tag == "{%s}SimulationInformation" % NS["oms"]
    (master,) = list(info)
    assert master.tag == "{%s}FixedStepMaster" % NS["oms"]
    assert master.get("description") == "oms-ma"
    assert float(master.get("stepSize")) == step
    assert float(master.get("relativeTolerance")) == tolerance

    experiment = root.find("ssd:DefaultExperiment", NS)
    assert float(experiment.get("startTime")) == float(md.defaultExperiment.startTime or 0)
    assert float(experiment.get("stopTime")) == float(md.defaultExperiment.stopTime)
    first, second = experiment.findall("ssd:Annotations/ssc:Annotation", NS)
    assert first.get("type") == "org.openmodelica"
    info = first.find("oms:Annotations/oms:SimulationInformation", NS)
    assert info.get("resultFile") == f"{name}_res.csv"
    assert second.get("type") == "com.opensimulationplatform"
    algorithm = second.find("osp:Algorithm/osp:FixedStepAlgorithm", NS)
    assert float(algorithm.get("baseStepSize")) == step


@pytest.mark.parametrize("name", SETS)
def test_sets_come_from_the_model_description(ssp_dir, parameters, name):
    """Each set lists every parameter of the FMU with its type, and its start value
    unless the set overrides it. Booleans at their start value are left out: fmpy
    0.3.32 would read their "false" as true."""
    got = read_set(ssp_dir, name)
    expected = [p for p, v in parameters.items()
                if v.type != "Boolean" or p in OVERRIDES[name]]
    assert list(got) == expected
    for pname, (ssv_type, text) in got.items():
        var = parameters[pname]
        want_type = "Integer" if var.type == "Enumeration" else var.type
        assert ssv_type == want_type, pname
        if pname in OVERRIDES[name]:
            assert typed_value(ssv_type, text) == OVERRIDES[name][pname], pname
        else:
            assert typed_value(ssv_type, text) == typed_value(ssv_type, var.start), pname


def test_linear_reference_has_the_same_static_deflection(ssp_dir):
    """c_lin x0 = m g at the defaults: the linear isolator rests at x = 0 like the QZS one."""
    p = {k: typed_value(*v) for k, v in read_set(ssp_dir, "LinearReference").items()}
    assert p["spring_model"] == 3
    assert p["c_lin"] * p["x0"] == pytest.approx(p["m"] * p["g"], rel=1e-5)


# --- fmpy.ssp -----------------------------------------------------------------------

def fmpy_parameter_set(ssp_file, ssp_dir, name):
    """The set `name` as fmpy.ssp.simulate_ssp takes it: simulate_ssp applies no
    binding of the SSD itself, only its parameter_set argument, with names prefixed by
    the component's. The values are the package's own resources/<name>.ssv."""
    from fmpy.ssp.ssd import Parameter, ParameterSet, read_ssd

    ssd = read_ssd(str(ssp_file))  # validates against the schemas
    (comp,) = ssd.system.elements
    params = []
    for pname, (ssv_type, text) in read_set(ssp_dir, name).items():
        # fmpy sets a Boolean as `value != 0.0`, so it needs a number, not "false".
        value = float(text in ("true", "1")) if ssv_type == "Boolean" else text
        params.append(Parameter(name=f"{comp.name}.{pname}", type=ssv_type, value=value))
    return ParameterSet(name=name, parameters=params)


@pytest.mark.parametrize("name", SETS)
def test_fmpy_ssp_matches_direct(ssp_file, ssp_dir, name):
    from fmpy.ssp.simulation import simulate_ssp

    res = simulate_ssp(str(ssp_file), stop_time=STOP, step_size=H_SSP,
                       parameter_set=fmpy_parameter_set(ssp_file, ssp_dir, name))
    assert len(res) == N_SSP
    got = {k: float(res[f"{COMPONENT}.{k}"][-1]) for k in COMPARED}
    assert_same(got, direct(name), f"fmpy.ssp {name}")
    # The system's own output connectors carry the component's values.
    for k in COMPARED:
        assert np.array_equal(res[k], res[f"{COMPONENT}.{k}"]), k


# Outputs compared row by row: the state, the body's acceleration and a running record.
ROW_OUTPUTS = ["x", "v", "a_body", "F_base", "x_max"]
# |x| <= 0.8 m, |v| <= 7 m/s, |a_body| and |F_base/m| below 100 m/s^2 (the paper's
# figures): 1e-9 of each is far below the integrator's own tolerance, and the measured
# difference is 0 (the same doStep calls with the same inputs are bit-identical).
ROW_TOL = 1e-9


def test_fmpy_ssp_rows_are_stamped_one_step_early(ssp_file):
    """docs/ssp.md's reading of simulate_ssp's rows: the row stamped t_k = k h holds the
    outputs at t_k + h (simulate_ssp records after the step from t_k, under t_k), and
    there is no row for the start. So row k of simulate_ssp is row k + 1 of
    fmpy.simulate_fmu on the same grid (whose row 0 is the start), equal to ROW_TOL,
    while the rows as stamped differ by a whole step's motion."""
    from fmpy.ssp.simulation import simulate_ssp

    ssp = simulate_ssp(str(ssp_file), stop_time=STOP, step_size=H_SSP)
    fmu = H.simulate(stop_time=STOP, output_interval=H_SSP, output=ROW_OUTPUTS)
    assert len(ssp) == N_SSP and len(fmu) == N_SSP + 1
    assert np.array_equal(ssp["time"], np.arange(N_SSP) * H_SSP)  # exact: 2^-10 steps
    assert np.array_equal(ssp["time"] + H_SSP, fmu["time"][1:])
    for k in ROW_OUTPUTS:
        shifted = np.max(np.abs(ssp[f"{COMPONENT}.{k}"] - fmu[k][1:]))
        assert shifted <= ROW_TOL, f"{k}: {shifted}"
    # As stamped, x is off by a step of motion: up to v h = 7 m/s * 1 ms at the impact.
    assert np.max(np.abs(ssp[f"{COMPONENT}.x"] - fmu["x"][:-1])) > 1e-3


def base_shock(t):
    """A half-sine base shock of 60 m/s^2 over 20 ms from t = 0.1 s (upward: negative)."""
    return -60.0 * math.sin(math.pi * (t - 0.1) / 0.02) if 0.1 <= t <= 0.12 else 0.0


def test_fmpy_ssp_drives_the_component_through_the_system_input(ssp_file):
    """simulate_ssp's `input` sets the system's a_base connector, and the connection
    carries it to the component's: the isolator is driven from outside. fmpy copies
    along connections after each step, so the FMU sees input(t_(k-1)) over the step
    from t_k (0 over the first), docs/ssp.md. A master loop of our own with that input
    gives the same rows (ROW_TOL); the shock changes the motion by far more."""
    from fmpy.ssp.simulation import simulate_ssp

    ssp = simulate_ssp(str(ssp_file), stop_time=STOP, step_size=H_SSP,
                       input={"a_base": base_shock})
    assert len(ssp) == N_SSP
    # The system's input connector shows input(t_k) in row k; the component's shows
    # the value that the connection has just copied to it, for the next step.
    times = np.arange(N_SSP) * H_SSP
    shock = np.array([base_shock(t) for t in times])
    assert np.array_equal(ssp["a_base"], shock)
    assert np.array_equal(ssp[f"{COMPONENT}.a_base"], shock)

    fmu, vr = H.co_simulation_instance("driven")
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        rows, seen = [], 0.0
        for t in times:
            fmu.setReal([vr["a_base"], vr["F_ext"]], [seen, 0.0])
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=H_SSP)
            rows.append(fmu.getReal([vr[k] for k in ROW_OUTPUTS]))
            seen = base_shock(t)
        fmu.terminate()
    finally:
        fmu.freeInstance()
    rows = np.array(rows)
    for i, k in enumerate(ROW_OUTPUTS):
        diff = np.max(np.abs(ssp[f"{COMPONENT}.{k}"] - rows[:, i]))
        assert diff <= ROW_TOL, f"{k}: {diff}"
    still = simulate_ssp(str(ssp_file), stop_time=STOP, step_size=H_SSP)
    # The shock moves the body: |dx| of millimetres, against ROW_TOL.
    assert np.max(np.abs(ssp[f"{COMPONENT}.x"] - still[f"{COMPONENT}.x"])) > 1e-4


def test_fmpy_ssp_parameter_connectors_read_zero(ssp_file, parameters):
    """docs/ssp.md: simulate_ssp records every connector, and it never reads the
    parameter connectors from the FMU: they show the 0.0 it starts every connector
    with, not the parameter (m is 100 kg)."""
    from fmpy.ssp.simulation import simulate_ssp

    res = simulate_ssp(str(ssp_file), stop_time=0.01, step_size=H_SSP)
    assert float(parameters["m"].start) > 0
    assert np.all(res[f"{COMPONENT}.m"] == 0.0)


# --- OMSimulator --------------------------------------------------------------------

def omsimulator():
    exe = shutil.which("OMSimulator")
    if exe is None:
        pytest.skip("OMSimulator is not on PATH (it is no dependency of the project; "
                    "docs/ssp.md says how to build it)")
    return exe


def run_omsimulator(exe, ssp_file, cwd, *args):
    package = Path(cwd) / ssp_file.name
    shutil.copyfile(ssp_file, package)
    proc = subprocess.run([exe, *args, package.name], cwd=cwd, capture_output=True,
                          text=True, timeout=600)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    # OMSimulator's messages start with their level ("info:", "warning:", "error:").
    # Its own warnings say, e.g., that it could not validate the SSD against its
    # schemas; the FMU's ("[fmi2Warning]": the rebound below -0.045 m) are the model's.
    assert not [line for line in out.splitlines() if line.startswith("error:")
                or line.startswith("warning:") and "[fmi2Warning]" not in line], out
    return out


def read_oms_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header = [h.strip() for h in rows[0]]
    return {h: np.array([float(r[i]) for r in rows[1:]]) for i, h in enumerate(header)}


def test_omsimulator_command_line_runs_the_package(ssp_file, tmp_path):
    """`OMSimulator QzsIsolator.ssp` runs the package as it is (to its own default stop
    time, 1 s: the command line sets start, stop and tolerance from its own options),
    and writes the result file the annotation names. With --stopTime and --tolerance
    of the FMU's DefaultExperiment it gives the direct run's records at 2 s (TOL)."""
    exe = omsimulator()
    run_omsimulator(exe, ssp_file, tmp_path)
    res = read_oms_csv(tmp_path / "QzsIsolator_res.csv")
    assert res["time"][-1] == pytest.approx(1.0, abs=1e-12)
    # OMSimulator names a signal model.system[.component].connector.
    system, component = "QzsIsolator.QzsIsolator", f"QzsIsolator.QzsIsolator.{COMPONENT}"
    assert f"{component}.x_max" in res and f"{system}.a_base" in res
    md = H.model_description()
    run_omsimulator(exe, ssp_file, tmp_path, f"--stopTime={md.defaultExperiment.stopTime}",
                    f"--tolerance={md.defaultExperiment.tolerance}")
    res = read_oms_csv(tmp_path / "QzsIsolator_res.csv")
    assert res["time"][-1] == pytest.approx(STOP, abs=1e-12)
    # Its CSV holds 12 significant digits: the values agree to half a unit of the 12th
    # (5e-12 relative: 9.4e-9 J of E_dissipated's 1883 J), with 2x margin.
    want = direct("PaperCase2")
    for k in COMPARED:
        got = float(res[f"{component}.{k}"][-1])
        assert abs(got - want[k]) <= max(TOL, 1e-11 * abs(want[k])), (k, got, want[k])
    # The system's outputs carry the component's. OMSimulator writes two rows at each
    # communication point, the first before it copies along the connections: compare
    # the last row of each time.
    last = np.append(res["time"][1:] != res["time"][:-1], True)
    assert len(np.unique(res["time"])) == last.sum() == 2001  # 0, 1 ms, ..., 2 s
    assert np.array_equal(res[f"{system}.x_max"][last], res[f"{component}.x_max"][last])


# --- libcosim -----------------------------------------------------------------------

NS_PER_S = 1_000_000_000


@pytest.fixture(scope="module")
def cosim():
    # libcosimpy is in requirements.txt: an ImportError is a failure, not a skip.
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.ERROR)
    import libcosimpy.CosimExecution as E
    import libcosimpy.CosimObserver as O
    import libcosimpy.CosimSlave as S

    return E, O, S


def libcosim_run(cosim, execution):
    """Run an execution to 2 s; the compared outputs and the slave's variable names."""
    E, O, _ = cosim
    assert execution.num_slaves() == 1
    observer = O.CosimObserver.create_last_value()
    assert execution.add_observer(observer)
    index = execution.slave_index_from_instance_name(COMPONENT)
    variables = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
    assert execution.simulate_until(int(STOP * NS_PER_S))
    values = observer.last_real_values(index, [variables[k] for k in COMPARED])
    return dict(zip(COMPARED, values)), variables


def require_integer_model_choices(variables):
    # libcosim ignores Enumeration variables: the model choices must be Integer.
    missing = [n for n in ("spring_model", "friction_model") if n not in variables]
    assert not missing, (f"libcosim does not see {missing}: it ignores Enumeration "
                         "variables, so they must be Integer variables")


def test_libcosim_case1_by_slave_api(cosim, fmu_file, parameters):
    """Paper case 1 set through libcosim's own API: a local slave, initial values."""
    E, _, S = cosim
    execution = E.CosimExecution.from_step_size(step_size=NS_PER_S // 1000)
    slave = S.CosimLocalSlave(fmu_path=str(Path(fmu_file).resolve()), instance_name=COMPONENT)
    index = execution.add_local_slave(local_slave=slave)
    variables = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
    require_integer_model_choices(variables)
    for pname, value in OVERRIDES["PaperCase1"].items():
        vr = parameters[pname].valueReference
        if parameters[pname].type == "Real":
            assert execution.real_initial_value(index, vr, float(value))
        else:
            assert execution.integer_initial_value(index, vr, int(value))
    got, _ = libcosim_run(cosim, execution)
    assert abs(got["x_max"] - CASE1_X_MAX) < 5e-5, got
    assert_same(got, direct("PaperCase1"), "libcosim slave API, case 1")


LIBCOSIM_VARIANTS = [v for v in VARIANTS if v[3] == "libcosim"]


@pytest.mark.parametrize("variant", LIBCOSIM_VARIANTS, ids=[v[0] for v in LIBCOSIM_VARIANTS])
def test_libcosim_ssp_matches_direct(cosim, ssp_dir, variant):
    """libcosim's SSP loader applies the component's binding: each *_libcosim SSD
    runs its own set."""
    E, _, _ = cosim
    file, _, name, _ = variant
    execution = E.CosimExecution.from_ssp_file(str(ssp_dir / file))  # the OSP step: 1 ms
    got, variables = libcosim_run(cosim, execution)
    require_integer_model_choices(variables)
    assert_same(got, direct(name), f"libcosim {file} ({name})")
    if name == "PaperCase1":
        assert abs(got["x_max"] - CASE1_X_MAX) < 5e-5, got
    # The sets differ where they should: a run that kept the defaults would not pass.
    if name != "PaperCase2":
        assert not math.isclose(got["x_max"], direct("PaperCase2")["x_max"], rel_tol=1e-6)


def test_libcosim_cannot_load_the_ssp_layout(cosim, ssp_file, ssp_dir):
    """Why the *_libcosim variants exist (docs/ssp.md): libcosim's parser needs
    startElement and endElement on every connection, so it refuses the SSP layout, whose
    system connects its own connectors, and with it the archive (it loads
    SystemStructure.ssd). Should a libcosim load them, the variants can go."""
    E, _, _ = cosim
    for path in (ssp_file, ssp_dir / "SystemStructure.ssd"):
        with pytest.raises(AssertionError, match="Unable to create execution"):
            E.CosimExecution.from_ssp_file(str(path))


def test_docs_recipes_run(tmp_path):
    """The Python recipes of docs/ssp.md run as written (from a directory holding the
    built target/fmu) and print what the docs say: case 1's x_max, 0.7035 m, through
    fmpy and through libcosim."""
    import re
    import sys

    docs = Path(__file__).resolve().parent.parent / "docs" / "ssp.md"
    blocks = re.findall(r"```python\n(.*?)```", docs.read_text(), re.S)
    assert len(blocks) == 3  # fmpy with a set, fmpy driven, libcosim
    (tmp_path / "target").mkdir()
    (tmp_path / "target" / "fmu").symlink_to(H.fmu_path().parent)
    for i, block in enumerate(blocks):
        # The driven recipe continues the first one (it uses `ssp`).
        code = blocks[0] + block if i == 1 else block
        proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path,
                              capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, proc.stderr
        if i != 1:
            x_max = float(re.findall(r"[-+0-9.e]+", proc.stdout.splitlines()[-1])[0])
            assert abs(x_max - CASE1_X_MAX) < 5e-5, proc.stdout
