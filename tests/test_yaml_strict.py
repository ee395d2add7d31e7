"""Strict YAML: encoding, duplicate keys, YAML types against the schema, unknown keys."""

import dataclasses
import os

import pytest
from pydrake.common.yaml import yaml_load_typed
from pydrake.multibody.plant import MultibodyPlantConfig

from avic_drake.errors import ConfigError
from avic_drake.yaml_strict import (
    Tagged,
    check_keys,
    check_schema,
    decode_text,
    load_file,
    parse,
    read_text,
)


class _FileError(ConfigError):
    pass


@dataclasses.dataclass(kw_only=True)
class _Pi:
    kp: float = 1.0
    name: str = "PI"


@dataclasses.dataclass(kw_only=True)
class _Ic:
    name: str = "IC"


@dataclasses.dataclass(kw_only=True)
class _Doc:
    description: str = ""
    duration: float = 1.0
    seed: int = 0
    follow: bool = True
    times: list[float] = dataclasses.field(default_factory=list)
    controllers: list[_Ic | _Pi] = dataclasses.field(default_factory=list)
    plant_config: MultibodyPlantConfig = dataclasses.field(default_factory=MultibodyPlantConfig)


def _check(text: str) -> None:
    check_schema(_Doc, parse(text, "s.yaml"), error=_FileError)


def test_drake_alone_accepts_a_quoted_number_which_is_why_this_exists():
    assert yaml_load_typed(schema=_Doc, data='duration: "0.2"', defaults=_Doc()).duration == 0.2
    with pytest.raises(_FileError, match=r"^duration: expected a number, got the string '0.2'$"):
        _check('duration: "0.2"')


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("description: 42", r"^description: expected a string, got the number 42$"),
        ("duration: true", r"^duration: expected a number, got the boolean true$"),
        ("seed: 1.5", r"^seed: expected an integer, got the number 1.5$"),
        ("seed: '3'", r"^seed: expected an integer, got the string '3'$"),
        ("follow: 1", r"^follow: expected true or false, got the number 1$"),
        ("times: 3", r"^times: expected a list, got the number 3$"),
        ("times: [0, 'a']", r"^times\[1\]: expected a number, got the string 'a'$"),
        ("durration: 1", r"^durration: unknown field of _Doc \(fields: description, duration"),
        ("controllers: [!_Pi {kp: '2'}]", r"^controllers\[0\].kp: expected a number"),
        ("controllers: [!Nope {}]", r"^controllers\[0\]: the tag !Nope is not one of !_Ic, !_Pi$"),
        ("controllers: [!_Ic {kp: 1}]", r"^controllers\[0\].kp: unknown field of _Ic"),
        (
            "plant_config: {penetration_allowance: 'x'}",
            r"^plant_config.penetration_allowance: "
            r"expected a number, got the string 'x'$",
        ),
        ("plant_config: {contact_model: 3}", r"^plant_config.contact_model: expected a string"),
        ("plant_config: {bogus: 3}", r"^plant_config.bogus: unknown field of MultibodyPlantConfig"),
        ("plant_config: 3", r"^plant_config: expected a mapping of MultibodyPlantConfig fields"),
        ("[1, 2]", r"^top level: expected a mapping of _Doc fields, got a list$"),
    ],
)
def test_a_value_of_the_wrong_yaml_type_is_named(text, match):
    with pytest.raises(_FileError, match=match):
        _check(text)


def test_valid_documents_pass():
    _check("{}")  # all defaults
    with pytest.raises(
        _FileError, match=r"^top level: expected a mapping of _Doc fields, got null"
    ):
        _check("")  # an empty file is no mapping
    _check(
        "description: d\nduration: 2\nseed: 4\nfollow: false\ntimes: [0, .inf, .nan]\n"
        "controllers: [!_Ic {name: a}, !_Pi {kp: 2}, {name: untagged}]\n"
        "plant_config: {time_step: 0.001, discrete_contact_approximation: similar}\n"
    )


def test_duplicate_keys_are_refused_with_both_lines():
    with pytest.raises(
        _FileError,
        match=r"^s.yaml: line 3: the key 'duration' appears twice "
        r"\(first on line 1\)$",
    ):
        parse("duration: 1\ndescription: x\nduration: 2\n", "s.yaml", error=_FileError)
    with pytest.raises(_FileError, match=r"line 2: the key 'kp' appears twice"):
        parse("c: !_Pi {kp: 1,\n kp: 2}", "s.yaml", error=_FileError)
    # Equal keys in different mappings are fine; YAML merge keys are not duplicates.
    assert parse("a: {x: 1}\nb: {x: 2}\n", "s") == {"a": {"x": 1}, "b": {"x": 2}}
    assert parse("base: &b {x: 1}\nd:\n  <<: *b\n  x: 2\n", "s")["d"] == {"x": 2}


def test_tags_are_kept():
    assert parse("c: !Foo {a: 1}", "s") == {"c": Tagged("Foo", {"a": 1})}
    assert parse("c: !Foo [1]", "s")["c"] == Tagged("Foo", [1])


def test_malformed_yaml_names_file_and_line():
    with pytest.raises(_FileError, match=r"^s.yaml: line 2: invalid YAML"):
        parse("a: 1\n b: [\n", "s.yaml", error=_FileError)


def test_non_utf8_and_binary_input_is_one_clear_error(tmp_path):
    path = tmp_path / "g.yaml"
    path.write_bytes(b"duration: 1\n" + bytes(range(128, 256)))
    with pytest.raises(_FileError, match=r"g.yaml: not UTF-8 text \(byte 0x80 at offset 12\)"):
        read_text(path, error=_FileError)
    path.write_bytes(os.urandom(2000) + b"\xff")  # random bytes: never valid text here
    with pytest.raises(_FileError, match=r"g.yaml: not (UTF-8 text|a text file)"):
        load_file(path, error=_FileError)
    with pytest.raises(
        _FileError, match=r"not a text file \(control character 0x00 at byte offset 3"
    ):
        decode_text(b"a: \x00", "g.yaml", error=_FileError)
    with pytest.raises(_FileError, match=r"control character 0x07 at byte offset 6"):
        decode_text("a: 'é\x07'".encode(), "g.yaml", error=_FileError)


def test_a_byte_order_mark_is_accepted(tmp_path):
    path = tmp_path / "bom.yaml"
    path.write_bytes(b"\xef\xbb\xbfduration: 0.5\n")
    text, doc = load_file(path)
    assert doc == {"duration": 0.5} and not text.startswith("\ufeff")
    with pytest.raises(ConfigError, match=r"offset 3"):
        decode_text(b"\xef\xbb\xbf\xff", "x")


def test_missing_file_and_folder(tmp_path):
    with pytest.raises(_FileError, match="file not found"):
        read_text(tmp_path / "nope.yaml", error=_FileError)
    with pytest.raises(_FileError, match="is a folder"):
        read_text(tmp_path, error=_FileError)


def test_check_keys_refuses_unknown_and_missing_keys():
    check_keys({"rules": 1}, ("rules", "error_labels"), "f.yaml")
    with pytest.raises(_FileError, match=r"^f.yaml: unknown key 'rulez' \(expected rules, "):
        check_keys({"rulez": 1}, ("rules", "error_labels"), "f.yaml", error=_FileError)
    with pytest.raises(ConfigError, match=r"missing key 'rules'"):
        check_keys({}, ("rules",), "f.yaml", required=("rules",))
    with pytest.raises(ConfigError, match=r"expected a mapping with keys rules, got list"):
        check_keys([], ("rules",), "f.yaml")


def test_a_controller_without_its_tag_is_refused_not_run_as_ic(tmp_path):
    """Drake reads an untagged union entry as the first alternative: `- {name: AVIC}` ran
    as constant impedance, exit 0 (an audit). Controllers must name their kind."""
    from avic_drake.scenario import ScenarioError, load_scenario

    path = tmp_path / "untagged.yaml"
    path.write_text(
        "duration: 0.2\ncontrollers:\n  - !ConstantImpedance {name: IC}\n  - {name: AVIC}\n"
    )
    with pytest.raises(
        ScenarioError, match=r"controllers\[1\]: a tag is needed .*!ConstantImpedance"
    ):
        load_scenario(str(path))
    path.write_text("duration: 0.2\ncontrollers:\n  - !AdaptiveVariableImpedance {name: AVIC}\n")
    _, scenario = load_scenario(str(path))
    assert type(scenario.controllers[0]).__name__ == "AdaptiveVariableImpedance"
