"""Hardened input files: every bad input is a one-line ``FILE: KEY: reason`` error (exit code
2, no traceback, at most 300 characters), and what can be checked before a run is checked by
``cdrm-cosim validate``: names, numbers, file reading, events and start values."""

from __future__ import annotations

import os
from pathlib import Path
from types import SimpleNamespace

import pytest

from cdrm_cosim import cli
from cdrm_cosim.loading.plant_groups import fmu_variable_refusal
from plant_models import datafiles
from plant_models.datafiles import ConfigError, from_table, valid_name
from plant_models.robot_files import load_robot_file, shipped_robots
from test_experiment_files import GOOD  # the same valid experiment

ROOT = Path(__file__).resolve().parents[1]
CDRM8 = (ROOT / "plant_models/families/cdrm/robots/cdrm8.toml").read_text()


def _write(tmp_path: Path, text: str, name: str = "exp.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _edited(tmp_path: Path, old: str, new: str) -> Path:
    assert old in GOOD, old
    return _write(tmp_path, GOOD.replace(old, new, 1))


def _event(time="0.05", target="plant.k", value="2.0") -> str:
    return GOOD.replace("[blocks.ref]", f"[[events]]\ntime = {time}\ntarget = \"{target}\"\nvalue = {value}\n\n[blocks.ref]")


def _refused(path: Path, capsys, key: str, fragment: str) -> str:
    """Validate ``path``: exit code 2 and one line ≤ 300 characters naming file, key, reason."""
    assert cli.main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert len(lines[0]) <= 300, lines[0]
    assert str(path) in lines[0], lines[0]
    assert f": {key}: " in lines[0] if key else True, lines[0]
    assert fragment in lines[0], lines[0]
    assert "Traceback" not in err
    return lines[0]


def _robot(tmp_path: Path, old: str, new: str, text: str = CDRM8) -> Path:
    assert old in text, old
    path = tmp_path / "robot.toml"
    path.write_text(text.replace(old, new, 1))
    return path


def _robot_refused(path: Path, key: str, fragment: str) -> str:
    with pytest.raises(ConfigError) as caught:
        load_robot_file(path)
    message = str(caught.value)
    assert "\n" not in message and len(message) <= 300, message
    assert message.startswith(f"{path}: "), message
    assert caught.value.key == key, message
    assert fragment in message, message
    return message


# -- 1. names --------------------------------------------------------------------------------

BAD_NAMES = ["/abs/path", "../../x", "a,b", "a\\nb", "", "9lives", "-x", "spa ce", "x" * 65, "é"]


@pytest.mark.parametrize("name", BAD_NAMES, ids=range(len(BAD_NAMES)))
def test_experiment_name_must_be_a_name(tmp_path, capsys, name):
    path = _edited(tmp_path, 'name = "good"', f'name = "{name}"')
    _refused(path, capsys, "experiment.name", "must be a name of 1-64 characters")


@pytest.mark.parametrize("name", ["a,b", "a\\nb", "../x", "x" * 65])
def test_block_name_must_be_a_name(tmp_path, capsys, name):
    path = _write(tmp_path, GOOD + f'\n[blocks."{name}"]\ntype = "saturation"\nperiod = 0.001\n')
    line = _refused(path, capsys, "", "must be a name of 1-64 characters")
    assert ": blocks." in line


def test_plant_name_must_be_a_name(tmp_path, capsys):
    path = _write(tmp_path, '[experiment]\nname = "p"\nduration = 0.1\n\n[plants."../up"]\nrobot = "cdrm8"\n'
                            'fidelity = "ideal-cable"\nperiod = 0.001\n')
    _refused(path, capsys, "plants.../up", "must be a name")


def test_variant_block_name_must_be_a_name(tmp_path, capsys):
    path = _write(tmp_path, GOOD + '\n[variants.x.blocks."a,b"]\ntype = "saturation"\n')
    _refused(path, capsys, "variants.x.blocks.a,b", "must be a name")


def test_robot_name_must_be_a_name(tmp_path):
    _robot_refused(_robot(tmp_path, 'name = "cdrm8"', 'name = "../cdrm8"'), "robot.name", "must be a name")


def test_name_pattern():
    for good in ("a", "_x", "a-b_1", "A" * 64, "cdrm8_adaptive_vs_pid"):
        assert valid_name(good) is None, good
    for bad in ("", "a\n", "\na", "1a", "-a", "a.b", "a/b", "a,b", "A" * 65):
        assert valid_name(bad), bad


@pytest.mark.parametrize("experiment", sorted((ROOT / "experiments").glob("*.toml")), ids=lambda p: p.stem)
def test_every_shipped_experiment_still_validates(experiment, capsys):
    assert cli.main(["validate", str(experiment)]) == 0, capsys.readouterr().err


# -- 2. numbers ------------------------------------------------------------------------------

ROBOT_NUMBERS = {
    "inf mass": ("link_mass = 0.08", "link_mass = inf", "inertia.link_mass", "must be finite, got inf"),
    "nan gravity": ("gravity = [0.0, 0.0, -9.81]", "gravity = [nan, 0, -9.81]", "geometry.gravity[0]", "must be finite"),
    "inf t_max": ("t_max = ", "t_max = inf #", "tension.t_max", "must be finite"),
    "huge drum": ("drum_radius = ", "drum_radius = 1e300 #", "drive.drum_radius", "must be <= 1000 m"),
    "huge stiffness": ("axial_stiffness = ", "axial_stiffness = 1e20 #", "cable.axial_stiffness", "must be <= 1e+12 N"),
    "huge gravity": ("gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, 0.0, -1e5]", "geometry.gravity", "within ±1000"),
    "many joints": ("n_joints = 4", "n_joints = 100000", "robot.n_joints", "must be <= 100"),
    "huge motion": ("duration = ", "duration = 1e300 #", "reference_motion.duration", "must be <= 1e+06 s"),
}


@pytest.mark.parametrize("case", sorted(ROBOT_NUMBERS))
def test_robot_numbers_are_finite_and_in_range(tmp_path, case):
    old, new, key, fragment = ROBOT_NUMBERS[case]
    _robot_refused(_robot(tmp_path, old, new), key, fragment)


@pytest.mark.parametrize("name", ["kntu", "lcdr"])
def test_other_families_refuse_non_finite_numbers(tmp_path, name):
    text = shipped_robots()[name].read_text()
    old = "mass = "
    assert old in text
    path = tmp_path / "robot.toml"
    path.write_text(text.replace(old, "mass = nan #", 1))
    _robot_refused(path, "inertia.mass", "must be finite")


def test_shipped_robots_are_within_the_ranges():
    for name in shipped_robots():
        load_robot_file(name)


TIMES = {
    "duration inf": ("duration = 0.1", "duration = inf", "experiment.duration", "must be finite"),
    "duration nan": ("duration = 0.1", "duration = nan", "experiment.duration", "must be finite"),
    "duration huge": ("duration = 0.1", "duration = 1e300", "experiment.duration", "between 1e-09 s and 1e+06 s"),
    "duration tiny": ("duration = 0.1", "duration = 1e-300", "experiment.duration", "not a whole number of nanoseconds"),
    "period huge": ("type = \"pid\"\nperiod = 0.001", "type = \"pid\"\nperiod = 1e300", "blocks.pid.period",
                    "between 1e-09 s and 1e+06 s"),
    "period inf": ("type = \"pid\"\nperiod = 0.001", "type = \"pid\"\nperiod = inf", "blocks.pid.period", "must be finite"),
    "offset huge": ("type = \"pid\"\nperiod = 0.001", "type = \"pid\"\nperiod = 0.001\noffset = 1e300",
                    "blocks.pid.offset", "between 0 and 1e+06 s"),
    "gain inf": ("kp = [50.0]", "kp = [inf]", "blocks.pid.params.kp[0]", "must be finite"),
    "start nan": ("x0 = 0.1", "x0 = nan", "blocks.plant.start.x0", "must be finite"),
    "seed negative": ('name = "good"', 'name = "good"\nseed = -1', "experiment.seed", "must be >= 0"),
    "decimation huge": ("[blocks.ref]", "[outputs]\ndecimation = 9223372036854775807\n\n[blocks.ref]",
                        "outputs.decimation", "must be <= 1e+09"),
}


@pytest.mark.parametrize("case", sorted(TIMES))
def test_experiment_numbers_are_finite_and_times_fit_the_tick_grid(tmp_path, capsys, case):
    old, new, key, fragment = TIMES[case]
    _refused(_edited(tmp_path, old, new), capsys, key, fragment)


def test_every_float_field_is_finite_by_default(tmp_path):
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class Plain:
        x: float = 0.0
        xs: tuple[float, ...] = ()
        table: dict[str, float] = None

    for table, key in (({"x": float("nan")}, "x"), ({"xs": [1.0, float("inf")]}, "xs[1]"),
                       ({"table": {"a": float("-inf")}}, "table.a")):
        with pytest.raises(ConfigError, match="must be finite") as caught:
            from_table(Plain, table, tmp_path / "f.toml")
        assert caught.value.key == key
    assert datafiles.finite(1.0) is None and datafiles.finite((1.0, float("nan")))


# -- 3. reading files ------------------------------------------------------------------------

def test_robot_file_that_is_a_device_is_not_read(tmp_path, capsys):
    path = _write(tmp_path, '[experiment]\nname = "p"\nduration = 0.1\n\n[plant]\nrobot = "/dev/zero"\n'
                            'fidelity = "ideal-cable"\nperiod = 0.001\n')
    _refused(path, capsys, "plant.robot", "not a regular file")


def test_experiment_file_that_is_a_directory(tmp_path, capsys):
    _refused(tmp_path, capsys, "", "is a directory")


def test_extends_a_directory(tmp_path, capsys):
    _refused(_write(tmp_path, 'extends = "."\n' + GOOD), capsys, "extends", "not a regular file")
    robot = tmp_path / "robot.toml"
    robot.write_text('extends = "."\n[robot]\nname = "v"\n')
    _robot_refused(robot, "extends", "not a regular file")


def test_oversized_file(tmp_path, capsys):
    path = _write(tmp_path, GOOD + "#" * 1_100_000 + "\n")
    _refused(path, capsys, "", "at most 1000000 bytes")


ENCODINGS = {
    "latin-1": lambda text: (text + "# café\n").encode("latin-1"),
    "utf-16": lambda text: text.encode("utf-16"),
    "binary": lambda text: bytes(range(256)) * 4,
    "nul byte": lambda text: text.encode() + b"\x00",
}


@pytest.mark.parametrize("encoding", sorted(ENCODINGS))
def test_files_that_are_not_utf8_text(tmp_path, capsys, encoding):
    path = tmp_path / "exp.toml"
    path.write_bytes(ENCODINGS[encoding](GOOD))
    line = _refused(path, capsys, "", "")
    assert any(word in line for word in ("UTF-8", "UTF-16", "binary")), line


def test_robot_file_not_utf8(tmp_path):
    path = tmp_path / "robot.toml"
    path.write_bytes(CDRM8.encode("utf-16"))
    _robot_refused(path, "", "UTF-16")


def test_unreadable_file(tmp_path, capsys, monkeypatch):
    path = _write(tmp_path, GOOD)
    if os.geteuid() == 0:  # root reads any file: make the open fail as for a user without permission
        def refuse(*args, **kwargs):
            raise PermissionError(13, "Permission denied")

        monkeypatch.setattr(datafiles, "open", refuse, raising=False)
    else:
        path.chmod(0)
    try:
        _refused(path, capsys, "", "cannot read: Permission denied")
    finally:
        path.chmod(0o644)


@pytest.mark.parametrize("depth", [40, 5000])
def test_deeply_nested_arrays(tmp_path, capsys, depth):
    path = _edited(tmp_path, "kp = [50.0]", "kp = " + "[" * depth + "1.0" + "]" * depth)
    _refused(path, capsys, "", "nested deeper than 32 levels")


def test_deeply_nested_tables(tmp_path, capsys):
    path = _write(tmp_path, GOOD + "\n[outputs]\n" + ".".join(["a"] * 200) + " = 1\n")
    _refused(path, capsys, "", "nested deeper than 32 levels")


def test_long_keys_and_values_are_cut(tmp_path, capsys):
    long_key = "k" * 100_000
    line = _refused(_edited(tmp_path, 'name = "good"', f'name = "good"\n{long_key} = 1'), capsys, "", "")
    assert f"{tmp_path / 'exp.toml'}: experiment.kkkk" in line
    line = _refused(_edited(tmp_path, 'name = "good"', f'name = "{"v" * 100_000}"'), capsys, "experiment.name",
                    "must be a name")
    line = _refused(_edited(tmp_path, 'type = "pid"', f'type = "{"t" * 100_000}"'), capsys, "blocks.pid.type",
                    "unknown block type")


def test_config_error_is_one_short_line():
    err = ConfigError("/some/file.toml", "a\nb" * 1000, "line one\nline two " + "x" * 10_000)
    text = str(err)
    assert "\n" not in text and len(text) <= datafiles.MAX_MESSAGE
    assert text.startswith("/some/file.toml: a\\nb")
    assert err.key.startswith("a\nb") and err.reason.startswith("line one")  # the full texts stay


# -- 4. events and start values --------------------------------------------------------------

EVENTS = {
    "list of strings": (_event(value='["a", "b"]'), "events[0].value[0]", "must be a number or a list of numbers"),
    "string": (_event(value='"heavy"'), "events[0].value", "must be a number"),
    "nan": (_event(value="nan"), "events[0].value", "must be finite"),
    "nested list": (_event(value="[[1.0]]"), "events[0].value[0]", "must be a number"),
    "unknown FMU variable": (_event(target="plant.nothing"), "events[0].target", "has no input or variable 'nothing'"),
    "unknown block parameter": (_event(target="pid.gain"), "events[0].target", "no settable parameter 'gain'"),
    "parameter of a block without any": (_event(target="ref.duration"), "events[0].target", "no settable parameter"),
    "FMU output": (_event(target="plant.position"), "events[0].target", "is an FMU output"),
    "fixed FMU parameter": (_event(target="plant.x0"), "events[0].target", "fixed FMU parameter"),
    "local FMU variable": (_event(target="plant.x"), "events[0].target", "cannot be set during the run"),
    "list for a scalar": (_event(value="[1.0, 2.0]"), "events[0].value", "is one number, got 2 values"),
    "wrong size for a block": (_event(target="pid.kp", value="[1.0, 2.0]"), "events[0].value", "cannot set pid.kp"),
    "after the end": (_event(time="0.5"), "events[0].time", "after the end of the run (experiment.duration = 0.1 s)"),
    "time inf": (_event(time="inf"), "events[0].time", "must be finite"),
}


@pytest.mark.parametrize("case", sorted(EVENTS))
def test_bad_events_are_refused_by_validate(tmp_path, capsys, case):
    text, key, fragment = EVENTS[case]
    _refused(_write(tmp_path, text), capsys, key, fragment)


@pytest.mark.parametrize("target, value", [("plant.k", "2.0"), ("plant.m", "[2.0]"), ("pid.kp", "[10.0]"),
                                           ("plant.force", "1.0")])
def test_good_events_still_validate(tmp_path, capsys, target, value):
    text = _event(target=target, value=value)
    if target == "plant.force":
        text = text.replace(', "pid.command -> plant.force"', "")
    assert cli.main(["validate", str(_write(tmp_path, text))]) == 0, capsys.readouterr().err


def test_event_at_the_end_time_validates(tmp_path, capsys):
    assert cli.main(["validate", str(_write(tmp_path, _event(time="0.1")))]) == 0, capsys.readouterr().err


def test_fmu_constants_and_fixed_parameters():
    variable = lambda causality, variability, initial="exact", type="Real": SimpleNamespace(  # noqa: E731
        causality=causality, variability=variability, initial=initial, type=type)
    assert "constant" in fmu_variable_refusal(variable("parameter", "constant"), "event")
    assert "constant" in fmu_variable_refusal(variable("output", "constant"), "start")
    assert "fixed" in fmu_variable_refusal(variable("parameter", "fixed"), "event")
    assert fmu_variable_refusal(variable("parameter", "fixed"), "start") is None
    assert fmu_variable_refusal(variable("parameter", "tunable"), "event") is None
    assert fmu_variable_refusal(variable("input", "continuous"), "event") is None
    assert fmu_variable_refusal(variable("parameter", "tunable", type="Integer"), "event") is None
    assert fmu_variable_refusal(variable("parameter", "fixed", type="Int32"), "start") is None
    assert "String" in fmu_variable_refusal(variable("parameter", "tunable", type="String"), "event")
    assert "start value" in fmu_variable_refusal(variable("output", "continuous", "calculated"), "start")


STARTS = {
    "string": ("x0 = 0.1", 'x0 = "far"', "blocks.plant.start.x0", "must be a number"),
    "list": ("x0 = 0.1", "x0 = [0.1]", "blocks.plant.start.x0", "must be a number"),
    # the FMU block may refuse it itself (then the key is blocks.plant.fmu)
    "output": ("x0 = 0.1", "position = 0.1", "", "cannot be"),
}


@pytest.mark.parametrize("case", sorted(STARTS))
def test_bad_start_values_are_refused(tmp_path, capsys, case):
    old, new, key, fragment = STARTS[case]
    _refused(_edited(tmp_path, old, new), capsys, key, fragment)


@pytest.mark.parametrize("value", ['"heavy"', "[0.5]", "nan"])
def test_bad_plant_start_values_are_refused(tmp_path, capsys, value):
    path = _write(tmp_path, '[experiment]\nname = "p"\nduration = 0.1\n\n[plant]\nrobot = "cdrm8"\n'
                            f'fidelity = "ideal-cable"\nperiod = 0.001\nstart = {{ payload_mass = {value} }}\n')
    _refused(path, capsys, "plant.start.payload_mass", "must be")


@pytest.mark.parametrize("model", ['["cdrm"]', "{ a = 1 }", "4"])
def test_robot_model_of_the_wrong_type(tmp_path, model):
    _robot_refused(_robot(tmp_path, 'model = "cdrm"', f"model = {model}"), "robot.model", "unknown robot family")
