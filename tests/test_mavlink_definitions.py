"""gcsplan.mavlink.definitions holds pymavlink's values, written out: check each against pymavlink."""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

from gcsplan.mavlink import definitions


def constants() -> dict[str, int]:
    return {k: v for k, v in vars(definitions).items() if k.startswith("MAV_") and isinstance(v, int)}


def test_every_constant_equals_pymavlinks_value() -> None:
    found = constants()
    assert len(found) == 21
    for name, value in found.items():
        assert value == getattr(mavlink, name), name


def test_command_names_are_pymavlinks() -> None:
    assert set(definitions.COMMAND_NAMES.values()) == {k for k in constants() if k.startswith("MAV_CMD_")}
    for value, name in definitions.COMMAND_NAMES.items():
        assert mavlink.enums["MAV_CMD"][value].name == name
        assert definitions.command_name(value) == name
    # a command gcsplan does not write is looked up in pymavlink
    assert definitions.command_name(mavlink.MAV_CMD_DO_CHANGE_SPEED) == "MAV_CMD_DO_CHANGE_SPEED"
    assert definitions.command_name(65000) == "MAV_CMD_65000"
