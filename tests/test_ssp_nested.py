"""SSP import of nested systems and connection transformations (docs/ssp.md): a package with
sub-systems built from our own exported FMUs runs as the same system exported flat, bitwise;
an ``ssc:LinearTransformation`` on a connection delivers factor · u + offset at the
communication point a plain connection delivers u (checked against the same loop closed
through a PID used as the gain); OMSimulator's suite packages that hold sub-systems or a
transformed connection run, compared with the values OMSimulator printed in the suite's own
test scripts; what stays refused is a one-line error.
"""

from __future__ import annotations

import re
import subprocess
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

import cdrm_cosim
from cdrm_cosim.loading.experiment import load_experiment
from cdrm_cosim.ssp.export import export_ssp
from cdrm_cosim.ssp.ssd import NS
from test_ssp import OMSIMULATOR, TWO_PLANTS, _edited, _in_process, _one_line_error, omsimulator  # noqa: F401

#: three generated plants: a and b coupled by their velocities, c driven by a's velocity too
#: (the fan-out a sub-system's input connector gives below)
THREE_PLANTS = TWO_PLANTS.replace('connections = ["a.velocity -> b.force", "b.velocity -> a.force"]',
                                  'connections = ["a.velocity -> b.force", "b.velocity -> a.force", '
                                  '"a.velocity -> c.force"]').replace("duration = 1.0", "duration = 0.5") + """
[blocks.c]
plant = "examples/mass_spring_damper"
period = 0.001
start = { k = 20.0 }
"""


def _q(name: str) -> str:
    prefix, local = name.split(":")
    return f"{{{NS[prefix]}}}{local}"


def _element(tag: str, parent: ET.Element | None = None, **attributes) -> ET.Element:
    return ET.Element(_q(tag), attributes) if parent is None else ET.SubElement(parent, _q(tag), attributes)


def _system(name: str, connectors: dict[str, str], elements: list, connections: list[str],
            parameters: dict[str, float] | None = None, prefix: str = "") -> ET.Element:
    """An ``ssd:System``: ``connectors`` name → kind (Real), ``connections`` ``"a.y -> .u"``
    (an empty element: the system itself), an inline parameter set with ``prefix``."""
    system = _element("ssd:System", name=name)
    if connectors:
        items = _element("ssd:Connectors", system)
        for connector, kind in connectors.items():
            _element("ssc:Real", _element("ssd:Connector", items, name=connector, kind=kind))
    if parameters:
        binding = _element("ssd:ParameterBinding", _element("ssd:ParameterBindings", system), prefix=prefix)
        values = _element("ssv:Parameters", _element("ssv:ParameterSet", _element("ssd:ParameterValues", binding),
                                                     version="1.0", name="p"))
        for parameter, value in parameters.items():
            _element("ssv:Real", _element("ssv:Parameter", values, name=prefix + parameter), value=repr(value))
    _element("ssd:Elements", system).extend(elements)
    if connections:
        items = _element("ssd:Connections", system)
        for text in connections:
            (start_element, start), (end_element, end) = (side.strip().split(".") for side in text.split("->"))
            _element("ssd:Connection", items, startElement=start_element, startConnector=start,
                     endElement=end_element, endConnector=end)
    return system


def _repackaged(flat: Path, out: Path, build) -> Path:
    """``flat`` with its top system replaced by ``build(components by name)`` (same FMUs and
    parameter files)."""
    with zipfile.ZipFile(flat) as source:
        root = ET.fromstring(source.read("SystemStructure.ssd"))
        system = root.find(_q("ssd:System"))
        components = {c.get("name"): c for c in system.find(_q("ssd:Elements"))}
        root.remove(system)
        root.insert(0, build(components))
        with zipfile.ZipFile(out, "w") as target:
            for item in source.infolist():
                data = ET.tostring(root, encoding="utf-8", xml_declaration=True) \
                    if item.filename == "SystemStructure.ssd" else source.read(item)
                target.writestr(item, data)
    return out


def _without_binding(component: ET.Element) -> ET.Element:
    """``component`` with its own parameter bindings taken away."""
    component.remove(component.find(_q("ssd:ParameterBindings")))
    return component


def _nested_three_plants(components: dict[str, ET.Element]) -> ET.Element:
    """a at the top; b two levels down (S.T.b) with its start values bound by S (prefix, over
    a wrong value T binds), c in S driven by S's force connector (fan-out into T and c)."""
    t = _system("T", {"force": "input", "velocity": "output"}, [_without_binding(components["b"])],
                [".force -> b.force", "b.velocity -> .velocity"], {"b.k": 7.0})
    s = _system("S", {"force": "input", "velocity": "output"}, [t, components["c"]],
                [".force -> T.force", ".force -> c.force", "T.velocity -> .velocity"],
                {"T.b.k": 50.0, "T.b.c": 0.5}, prefix="set.")
    return _system("three_plants", {}, [components["a"], s], ["a.velocity -> S.force", "S.velocity -> a.force"])


@pytest.fixture(scope="module")
def three_plants(tmp_path_factory):
    """The three-plant experiment exported flat, and our run of the experiment file itself
    (0.5 s at 1 ms: no SSP reading on its way)."""
    directory = tmp_path_factory.mktemp("three_plants")
    toml = directory / "three_plants.toml"
    toml.write_text(THREE_PLANTS)
    flat = export_ssp(load_experiment(toml), directory / "flat.ssp").path
    return flat, cdrm_cosim.run(toml, out=directory / "toml_run", jobs=1).results


# --------------------------------------------------------------------------- nested systems


def test_a_nested_package_runs_as_the_flat_system_bitwise(three_plants, tmp_path):
    """The three plants with b two levels down and c one (see ``_nested_three_plants``) run as
    the experiment file of the flat system, column for column, bitwise."""
    flat, ours = three_plants
    nested = _repackaged(flat, tmp_path / "nested.ssp", _nested_three_plants)
    run = cdrm_cosim.run(nested, out=tmp_path / "run", jobs=1)
    assert list(run.metadata["blocks"]) == ["a", "S_T_b", "S_c"]
    assert run.metadata["blocks"]["S_T_b"]["start_values"] == {"k": 50.0, "c": 0.5}
    renamed = {"a": "a", "S_T_b": "b", "S_c": "c"}
    columns = [c for c in run.results.columns if c != "time"]
    assert len(columns) == len(ours.columns) - 1 == 9
    for column in columns:
        block, _, port = column.partition(".")
        original = ours[f"{renamed[block]}.{port}"].to_numpy()
        assert run.results[column].to_numpy().tobytes() == original.tobytes(), column
    assert np.abs(ours["c.position"]).max() > 1e-4  # the fan-out moves c


def test_a_sub_system_connector_value_starts_what_it_drives(three_plants, tmp_path):
    """A sub-system input connector driven by nothing, given a value by the top system's
    binding (``S.force``), gives it to the input it passes to (c.force = 0.25 N all along)."""
    flat, _ours = three_plants

    def build(components):
        s = _system("S", {"force": "input"}, [components["c"]], [".force -> c.force"])
        return _system("top", {}, [s], [], {"S.force": 0.25})

    run = cdrm_cosim.run(_repackaged(flat, tmp_path / "valued.ssp", build), out=tmp_path / "run", jobs=1)
    assert run.metadata["blocks"]["S_c"]["start_values"] == {"k": 20.0, "force": 0.25}
    assert run.results["S_c.acceleration"].iloc[1] != 0.0  # the force acts from the first step


# --------------------------------------------------------------------------- transformations

LINEAR = '<ssc:LinearTransformation factor="2.0" offset="0.5" />'

#: the loop of TWO_PLANTS with b driven by 2 a.velocity + 0.5 through a PID used as the gain:
#: kp (r - y) with r = a.velocity, y = -0.25 (a constant quintic), no I and D terms
PID_GAIN = TWO_PLANTS.replace('connections = ["a.velocity -> b.force", "b.velocity -> a.force"]',
                              'connections = ["a.velocity -> gain.reference", "offset.q -> gain.measurement", '
                              '"gain.command -> b.force", "b.velocity -> a.force"]').replace(
    "duration = 1.0", "duration = 0.5") + """
[blocks.gain]
type = "pid"
period = 0.001
params = { kp = [2.0] }

[blocks.offset]
type = "quintic"
period = 0.001
params = { start = [-0.25], end = [-0.25], duration = 1.0 }
"""


def test_a_linear_transformation_gives_factor_u_plus_offset_at_the_same_step(tmp_path):
    """a.velocity -> b.force with factor 2, offset 0.5: the value b receives (the recorded
    output of the connection's linear block) is 2 a.velocity + 0.5 in every row, and the run
    equals, bitwise, the loop closed through a feed-through PID computing 2 (v + 0.25)."""
    toml = tmp_path / "two.toml"
    toml.write_text(TWO_PLANTS.replace("duration = 1.0", "duration = 0.5"))
    flat = export_ssp(load_experiment(toml), tmp_path / "flat.ssp").path
    transformed = _edited(flat, tmp_path / "linear.ssp", 'endElement="b" endConnector="force" />',
                          f'endElement="b" endConnector="force">{LINEAR}</ssd:Connection>')
    ours = cdrm_cosim.run(transformed, out=tmp_path / "run", jobs=1).results
    received = ours["b_force_linear.y"].to_numpy()
    np.testing.assert_array_equal(received, 2.0 * ours["a.velocity"].to_numpy() + 0.5)
    reference = tmp_path / "pid_gain.toml"
    reference.write_text(PID_GAIN)
    pid = cdrm_cosim.run(reference, out=tmp_path / "pid", jobs=1).results
    assert received.tobytes() == pid["gain.command"].to_numpy().tobytes()
    for column in ("a.position", "a.velocity", "b.position", "b.velocity"):
        assert ours[column].to_numpy().tobytes() == pid[column].to_numpy().tobytes(), column
    assert np.abs(ours["b.position"]).max() > 1e-3


def test_transformations_through_sub_system_connectors_compose(three_plants, tmp_path):
    """factor 2, offset 0.5 into S.force and factor -1, offset 1 from S.force on to c.force:
    c receives -(2 v + 0.5) + 1 = -2 v + 0.5."""
    flat, _ours = three_plants

    def build(components):
        s = _system("S", {"force": "input"}, [components["c"]], [".force -> c.force"])
        top = _system("top", {}, [components["a"], s], ["a.velocity -> S.force"])
        _element("ssc:LinearTransformation", top.find(f"{_q('ssd:Connections')}/{_q('ssd:Connection')}"),
                 factor="2", offset="0.5")
        _element("ssc:LinearTransformation", s.find(f"{_q('ssd:Connections')}/{_q('ssd:Connection')}"),
                 factor="-1", offset="1")
        return top

    ours = cdrm_cosim.run(_repackaged(flat, tmp_path / "composed.ssp", build), out=tmp_path / "run", jobs=1).results
    np.testing.assert_array_equal(ours["S_c_force_linear.y"], -2.0 * ours["a.velocity"] + 0.5)


# --------------------------------------------------------------------------- OMSimulator's packages


def _git(*args: str) -> str:
    return subprocess.run(["git", f"--git-dir={OMSIMULATOR}", *args], capture_output=True, text=True,
                          check=True).stdout


def test_omsimulator_linear_transformation_package(omsimulator, tmp_path):
    """LinearTransformation: Gain1.y -> Add1.u1 with factor 2, offset 3 (Gain1.u unconnected,
    0). The suite's LinearTransformation1.py prints OMSimulator's values after the run:
    Gain1.y 0.0, Add1.u1 3.0; Add1.y = k1 u1 + k2 u2 = 3 from the first step on."""
    script = _git("show", "HEAD:testsuite/tests/simulation/LinearTransformation1.py")
    printed = {m[0]: float(m[1]) for m in re.findall(r"^## info:\s+default\.(\w+\.\w+): (\S+)$", script, re.M)}
    assert printed == {"Gain1.y": 0.0, "Add1.u1": 3.0}
    experiment = tmp_path / "steps.toml"
    experiment.write_text(f'ssp = "{omsimulator("LinearTransformation")}"\n\n[blocks.Add1]\nperiod = 0.001\n\n'
                          "[blocks.Gain1]\nperiod = 0.001\n")
    results = cdrm_cosim.run(experiment, out=tmp_path / "run", jobs=1).results
    assert len(results) == 1001
    assert results["Gain1.y"].iloc[-1] == printed["Gain1.y"]
    assert results["Add1_u1_linear.y"].iloc[-1] == printed["Add1.u1"]
    assert (results["Add1.y"].iloc[1:] == 3.0).all()


def _lua_result(name: str) -> tuple[str, dict[str, float]]:
    """The deleted Lua test ``testsuite/simulation/NAME.lua`` of the suite (read from the commit
    before the one that removed it): its text and the values it printed after the simulation."""
    path = f"testsuite/simulation/{name}.lua"
    removed = _git("rev-list", "-1", "HEAD", "--", path).strip()
    text = _git("show", f"{removed}^:{path}")
    after = text[text.index("-- info:    Simulation"):]
    after = after[:after.index("Final Statistics")]
    return text, {m[0]: float(m[1]) for m in re.findall(r"co_sim\.(\S+)\s*: (\S+)", after)}


@pytest.mark.parametrize("name", ["import_export_parameters1", "import_export_parameters2",
                                  "import_export_parameters3"])
def test_omsimulator_nested_parameter_packages(omsimulator, tmp_path, name):
    """A system with an (empty) sub-system ``foo`` and three adders, parameters in SSV files
    and inline at every level, system parameter connectors k_cref -> addP.k1 and T_cref ->
    addI.k2, the system input Input_cref -> addP.u1. The suite's Lua test sets Input_cref to
    -3.7 and prints OMSimulator's values after the run: the connectors' values win over the
    components' bindings (addP.k1 30, addI.k2 20), addP.y = 30 · -3.7 - 1 · 0 = -111, and the
    system output Output_cref is addP.y. Our run, given the same input, to the printed digits."""
    script, printed = _lua_result(name)
    given = float(re.search(r'co_sim\.Input_cref", (\S+)\)', script).group(1))
    ssp = omsimulator(name)
    experiment = tmp_path / "input.toml"
    experiment.write_text(f'ssp = "{ssp}"\n\n[blocks.addP]\nstart = {{ u1 = {given!r} }}\n')
    run = cdrm_cosim.run(experiment, out=tmp_path / "run", jobs=1)
    starts = run.metadata["blocks"]
    ours = {"addP.k1": starts["addP"]["start_values"]["k1"], "addP.k2": starts["addP"]["start_values"]["k2"],
            "addP.u1": starts["addP"]["start_values"]["u1"], "addI.k2": starts["addI"]["start_values"]["k2"],
            "addP.y": run.results["addP.y"].iloc[-1], "Output_cref": run.results["addP.y"].iloc[-1]}
    for key, value in ours.items():
        assert float(f"{value:.14g}") == printed[key], (key, value, printed[key])  # Lua prints %.14g
    assert (run.results["addP.y"] == printed["addP.y"]).all()


# --------------------------------------------------------------------------- still refused


def _one_system(components, inner_connections, outer_connections, connectors=None):
    s = _system("S", connectors or {"force": "input", "velocity": "output"}, [components["b"]], inner_connections)
    return _system("top", {}, [components["a"], s], outer_connections)


@pytest.mark.parametrize("case, build, fragments", [
    ("undriven", lambda c: _one_system(c, [".force -> b.force", "b.velocity -> .velocity"], ["S.velocity -> a.force"]),
     ("ssd:System 'S': ssd:Connector 'force'", "drives S.b.force but is driven by nothing and has no value")),
    ("cycle", lambda c: _one_system(c, [".extra -> .force", ".force -> .extra", ".force -> b.force"], [],
                                    {"force": "input", "extra": "input"}),
     ("ssd:System 'S': ssd:Connection force -> b.force",
      "a cycle of pass-through connectors: S.force -> S.extra -> S.force")),
    ("clash", lambda c: _system("top", {}, [c["a"], _system("S", {}, [c["b"]], []), _renamed(c["c"], "S_b")], []),
     ("ssd:Component 'S_b'", "its block name 'S_b'", "that of ssd:Component 'S.b' too")),
    ("two drivers", lambda c: _one_system(c, [".force -> b.force", "b.velocity -> .force"], ["a.velocity -> S.force"]),
     ("SystemStructure.ssd: ssd:Connection a.velocity -> S.force",
      "S.force is driven by two connections (the other: ssd:Connection b.velocity -> force)")),
    ("no FMU", lambda c: _system("top", {}, [_system("S", {}, [], [])], []),
     ("SystemStructure.ssd", "no FMU component in the system or its sub-systems")),
])
def test_what_cannot_be_resolved_is_a_one_line_error(three_plants, tmp_path, case, build, fragments):
    bad = _repackaged(three_plants[0], tmp_path / "bad.ssp", build)
    _one_line_error(_in_process("run", bad, "--out", tmp_path / "r"), "bad.ssp: ", *fragments)


def _renamed(component: ET.Element, name: str) -> ET.Element:
    component.set("name", name)
    return component


@pytest.mark.parametrize("transformation, fragments", [
    ('<ssc:BooleanMappingTransformation />', ("ssc:BooleanMappingTransformation is not supported",)),
    ('<ssc:LinearTransformation factor="two" />', ("'two' is not an xs:double",)),
])
def test_unsupported_transformations_are_one_line_errors(three_plants, tmp_path, transformation, fragments):
    bad = _edited(three_plants[0], tmp_path / "bad.ssp", 'endElement="c" endConnector="force" />',
                  f'endElement="c" endConnector="force">{transformation}</ssd:Connection>')
    _one_line_error(_in_process("run", bad, "--out", tmp_path / "r"),
                    "bad.ssp: SystemStructure.ssd: ssd:Connection a.velocity -> c.force", *fragments)


@pytest.mark.parametrize("name, fragments", [
    ("dcmotor", ("ssd:Component 'SuT.edrive_mass'", "implementation 'ModelExchange' is not supported")),
    ("pwmtest", ("ssd:Component 'SCSystem.circuit'", "implementation 'ModelExchange' is not supported")),
    ("acvs_compositeModel", ("ssd:System 'valve': ssd:Connection valve_model.pB -> p1",
                             "valve.p1 is driven by two connections")),
    ("import_hierarchical_ssv_sources", ("no FMU component in the system or its sub-systems",)),
])
def test_omsimulator_nested_packages_we_refuse_say_why(omsimulator, tmp_path, name, fragments):
    _one_line_error(_in_process("run", omsimulator(name), "--out", tmp_path / "r"), f"{name}.ssp", *fragments)


def test_the_linear_block_applies_factor_and_offset_per_element():
    """The block a transformed connection goes through: per element factor · u + offset, lists
    of 1 entry broadcast (an array port's connectors may carry transformations of their own)."""
    from cdrm_cosim.blocks.python_block import BLOCK_TYPES
    from plant_models.datafiles import from_table

    cls = BLOCK_TYPES["linear"]
    block = cls("t", 1_000_000, from_table(cls.Parameters, {"factor": [2.0, -3.0], "offset": [0.5]},
                                           Path("x.toml"), "blocks.t"))
    block.setup()
    block.initialize(0.0)
    block.inputs["u"][:] = [1.25, 4.0]
    block.step(0.0, 1e-3)
    np.testing.assert_array_equal(block.outputs["y"], [3.0, -11.5])


def test_transformed_connections_refuse_gauss_seidel(three_plants, tmp_path):
    """Under Gauss-Seidel a plain connection reads the fresh output of a source stepped before
    in the tick; the linear block reads the value published at t: refused, not run otherwise."""
    _edited(three_plants[0], tmp_path / "linear.ssp", 'endElement="c" endConnector="force" />',
            f'endElement="c" endConnector="force">{LINEAR}</ssd:Connection>')
    experiment = tmp_path / "gs.toml"
    experiment.write_text('ssp = "linear.ssp"\n\n[experiment]\ncoupling = "gauss-seidel"\n')
    _one_line_error(_in_process("run", experiment, "--out", tmp_path / "r"), "gs.toml: experiment.coupling",
                    "'gauss-seidel' with the transformed connections of linear.ssp (c_force_linear) is not supported")
