"""The parameter table: names fit MAVLink, defaults are valid, bad values are refused with a reason."""

import math

import pytest

from autopilot.vocabulary.params import (
    PARAM_NAME_MAX,
    PARAMS,
    ParamError,
    ParamType,
    defaults,
    parse_value_for,
    validate,
    validate_set,
)


def test_names_fit_mavlink_and_types_are_ones_every_gcs_keeps():
    for name, p in PARAMS.items():
        assert len(name) <= PARAM_NAME_MAX, name
        assert name == name.upper()
        assert p.ptype in (ParamType.INT8, ParamType.INT16, ParamType.INT32, ParamType.REAL32)
        assert p.doc and p.group


def test_defaults_are_valid_and_consistent():
    d = defaults()
    for name, value in d.items():
        assert validate(name, value) == value
    assert validate_set(d) == []


@pytest.mark.parametrize("value, reason", [
    (math.nan, "NaN"),
    (math.inf, "infinite"),
    (-math.inf, "infinite"),
    (1e9, "out of range"),
    ("12", "not a number"),
    (True, "not a number"),
])
def test_bad_values_are_refused_with_a_reason(value, reason):
    with pytest.raises(ParamError) as err:
        validate("PID_KP", value)
    assert reason in err.value.reason


def test_integer_parameters_refuse_fractions_and_unknown_choices():
    with pytest.raises(ParamError, match="not an integer"):
        validate("CTL_TYPE", 1.5)
    assert validate("CTL_TYPE", 1.0) == 1.0
    with pytest.raises(ParamError, match="out of range"):
        validate("CTL_TYPE", 3)


def test_unknown_name_is_refused():
    with pytest.raises(ParamError, match="unknown parameter"):
        validate("NO_SUCH_PARAM", 1.0)


def test_operator_text_is_parsed_and_checked():
    assert parse_value_for("L1_GAMMA", " 2e4 ") == 2e4
    with pytest.raises(ParamError, match="not a number"):
        parse_value_for("L1_GAMMA", "fast")


def test_inconsistent_combinations_are_reported():
    d = defaults()
    d.update(LOOP_RATE_HZ=10, L1_WC=40.0)
    names = {e.name for e in validate_set(d)}
    assert "L1_WC" in names
    d = defaults()
    d.update(L1_ADAPT_METH=0, L1_GAMMA=1e5)
    assert any(e.name == "L1_GAMMA" and "Euler" in e.reason for e in validate_set(d))


def test_format_names_enumerations():
    assert PARAMS["CTL_TYPE"].format(2.0) == "2 (EXTENDED)"
