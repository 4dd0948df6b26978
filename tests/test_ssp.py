"""The SSP 1.0 package target/fmu/QzsIsolator.ssp (written by ./build-fmu through
scripts/make-ssp): its layout, the SSP 1.0 schemas (the ones fmpy ships), the parameter
sets against the FMU's own model description, and the sets run through two SSP
importers, fmpy.ssp.simulate_ssp and libcosim's SSP loader (libcosimpy), against
direct fmpy runs of the FMU with the same start values. Also paper case 1 through
libcosim, by its own slave API and by the SSP: x_max 0.7035 m.
"""

from __future__ import annotations

import math
import os
import zipfile
from pathlib import Path

import pytest
from lxml import etree

from qzs import fmu as H

SETS = ["PaperCase2", "PaperCase1", "LinearReference"]  # SystemStructure.ssd's order
OVERRIDES = {
    "PaperCase2": {},
    "PaperCase1": dict(H.CASE1_START_VALUES),  # friction_model=1, x0=0, b0=2805.57
    "LinearReference": {"spring_model": 3},
}
COMPONENT = "isolator"
STOP = 2.0
# What the comparisons read at 2 s. The running extremes and the integrator do not
# depend on the communication grid, so the importers' results are bit-identical to a
# direct run; the tolerance is the 1e-9 (m, J), the measured difference 0.
COMPARED = ["x_max", "x_min", "E_dissipated"]
TOL = 1e-9
CASE1_X_MAX = 0.7035  # m, paper case 1 (x_max 0.703 m, eq. 4) to the 4 digits
NS_SSD = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
NS_SSV = "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"


def schema(name):
    import fmpy.ssp

    return etree.XMLSchema(file=os.path.join(os.path.dirname(fmpy.ssp.__file__), "schema", name))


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
        assert set(names) == {"SystemStructure.ssd", "PaperCase1.ssd", "LinearReference.ssd",
                              "resources/QzsIsolator.fmu",
                              *(f"resources/{s}.ssv" for s in SETS)}
        for i in infos:
            assert i.date_time == (1980, 1, 1, 0, 0, 0), i.filename
            assert i.external_attr >> 16 == 0o644, i.filename
        # The FMU inside is the one ./build-fmu wrote, byte for byte.
        assert z.read("resources/QzsIsolator.fmu") == H.fmu_path().read_bytes()


def test_schemas(ssp_dir):
    """Every SSD and SSV of the package is valid SSP 1.0 (fmpy's copies of the schemas)."""
    ssd_schema = schema("SystemStructureDescription.xsd")
    ssv_schema = schema("SystemStructureParameterValues.xsd")
    ssds = sorted(ssp_dir.glob("*.ssd"))
    ssvs = sorted((ssp_dir / "resources").glob("*.ssv"))
    assert len(ssds) == 3 and len(ssvs) == 3
    for path, s in [(p, ssd_schema) for p in ssds] + [(p, ssv_schema) for p in ssvs]:
        doc = etree.parse(str(path))
        assert s.validate(doc), f"{path.name}: {s.error_log}"


def test_system_structure(ssp_dir):
    """One component, the FMU, with the FMU's outputs as connectors (names and types
    from its model description), bound to exactly one set: each variant SSD to its own,
    SystemStructure.ssd to the defaults (PaperCase2). SPEC 2.1: SSP 1.0 section 5.3.3
    gives a later binding priority (OMSimulator applies the last, libcosim the first),
    so a second binding would make the package ambiguous. Each SSD's system has its own
    name (OMSimulator's variant API refuses repeated ones)."""
    md = H.model_description()
    outputs = {v.name: v.type for v in md.modelVariables if v.causality == "output"}
    names = set()
    for ssd_name, own in [("SystemStructure.ssd", "PaperCase2"),
                          ("PaperCase1.ssd", "PaperCase1"),
                          ("LinearReference.ssd", "LinearReference")]:
        root = etree.parse(str(ssp_dir / ssd_name)).getroot()
        names.add(root.get("name"))
        assert root.find(f"{NS_SSD}System").get("name") == root.get("name")
        (comp,) = root.iter(f"{NS_SSD}Component")
        assert comp.get("name") == COMPONENT and comp.get("source") == "resources/QzsIsolator.fmu"
        conns = {c.get("name"): (c.get("kind"), etree.QName(c[0]).localname)
                 for c in comp.iter(f"{NS_SSD}Connector")}
        assert conns == {n: ("output", "Integer" if t == "Enumeration" else t)
                         for n, t in outputs.items()}
        sources = [b.get("source") for b in root.iter(f"{NS_SSD}ParameterBinding")]
        assert sources == [f"resources/{own}.ssv"], ssd_name
        # The layout both importers accept: no system connectors, no connections.
        system = root.find(f"{NS_SSD}System")
        assert system.find(f"{NS_SSD}Connectors") is None
        assert system.find(f"{NS_SSD}Connections") is None
    assert names == {"QzsIsolator", "QzsIsolator_PaperCase1", "QzsIsolator_LinearReference"}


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

    # simulate_ssp advances time by adding step_size: 2**-10 s lands on 2 s exactly
    # (1e-3 s would take a 2001st step to 2.001 s).
    res = simulate_ssp(str(ssp_file), stop_time=STOP, step_size=2.0 ** -10,
                       parameter_set=fmpy_parameter_set(ssp_file, ssp_dir, name))
    assert len(res) == 2048
    got = {k: float(res[f"{COMPONENT}.{k}"][-1]) for k in COMPARED}
    assert_same(got, direct(name), f"fmpy.ssp {name}")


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


@pytest.mark.parametrize("ssd", ["QzsIsolator.ssp", "SystemStructure.ssd",
                                 "PaperCase1.ssd", "LinearReference.ssd"])
def test_libcosim_ssp_matches_direct(cosim, ssp_file, ssp_dir, ssd):
    """libcosim's SSP loader applies the component's binding: the archive and
    SystemStructure.ssd run PaperCase2 (the defaults), each variant SSD its own set."""
    E, _, _ = cosim
    name = {"PaperCase1.ssd": "PaperCase1", "LinearReference.ssd": "LinearReference"}.get(
        ssd, "PaperCase2")
    path = ssp_file if ssd.endswith(".ssp") else ssp_dir / ssd
    execution = E.CosimExecution.from_ssp_file(str(path))  # the SSD's algorithm: 1 ms steps
    got, variables = libcosim_run(cosim, execution)
    require_integer_model_choices(variables)
    assert_same(got, direct(name), f"libcosim {ssd} ({name})")
    if name == "PaperCase1":
        assert abs(got["x_max"] - CASE1_X_MAX) < 5e-5, got
    # The sets differ where they should: a run that kept the defaults would not pass.
    if name != "PaperCase2":
        assert not math.isclose(got["x_max"], direct("PaperCase2")["x_max"], rel_tol=1e-6)
