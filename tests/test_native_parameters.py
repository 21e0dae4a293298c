"""The carbody's one C list of vehicle parameters (docs/design.md §7.2): cv_parameters.h is
generated from the interface table at build time, travels in the FMU's sources and the
instantiation token, and the C names no scalar parameter by hand."""

from __future__ import annotations

import dataclasses
import re

import pytest

from fmu_carbody.fmu import interface
from fmu_carbody.fmu.native import CARBODY, package
from fmu_carbody.fmu.native.carbody import parameters
from fmu_carbody.model.parameters import VehicleParameters

from .native_support import DATA

SCALARS = [p for p in interface.PARAMETERS if p.index is None]
ROW = re.compile(r"X\((\w+), (\w+), (VR_\w+), (CV_RULE_\w+)\)")


def header_rows(text: str) -> list[tuple[str, ...]]:
    return ROW.findall(text)


def test_the_parameter_list_is_the_interface_tables():
    """One row per scalar of the interface table, in value-reference order, naming a
    VehicleParameters field, the value reference of the FMU variable of that name in the
    generated variable table, and the rule of the declared minimum."""
    rows = header_rows(parameters.parameters_header())
    assert [r[1] for r in rows] == [p.field for p in SCALARS]
    fields = {f.name for f in dataclasses.fields(VehicleParameters)}
    variables = package.variables_header(CARBODY)
    names = [v.name for v in CARBODY.variables()]
    for (ident, field, vr, rule), p in zip(rows, SCALARS, strict=True):
        assert ident == field.upper() and field in fields
        m = re.search(rf"#define {vr} (\d+)u /\* (\S+) \*/", variables)
        assert m and m.group(2) == p.name and int(m.group(1)) == names.index(p.name)
        # Positive: declared min = the smallest double above 0; non-negative: min = 0.
        assert rule == {True: "CV_RULE_POSITIVE", False: "CV_RULE_NON_NEGATIVE"}[p.minimum > 0]
    assert f"#define CV_N_SCALAR_PARAMETERS {len(SCALARS)}" in parameters.parameters_header()


def test_the_header_is_staged_with_the_sources_and_enters_the_token(tmp_path):
    package.stage_sources(CARBODY, 2, tmp_path)
    staged = (tmp_path / parameters.PARAMETERS_HEADER).read_text(encoding="utf-8")
    assert staged == parameters.parameters_header()
    token = package.guid(CARBODY)
    changed = parameters.parameters_header().replace("CV_RULE_NON_NEGATIVE", "CV_RULE_POSITIVE")
    edited = dataclasses.replace(CARBODY, generated={parameters.PARAMETERS_HEADER: lambda: changed})
    assert package.guid(edited) != token


@pytest.mark.parametrize(
    "path",
    [
        CARBODY.path("carbody_fmu.c"),
        CARBODY.path("carbody_model.c"),
        CARBODY.path("carbody_model.h"),
        DATA / "native_probe.c",
    ],
    ids=lambda p: p.name,
)
def test_the_c_names_no_scalar_parameter_by_hand(path):
    """No list of the scalars written out: no enum entry, switch case or list of their ids
    (CV_P_<ID>), no copy from the values (v[VR_...]), no field-by-field comparison; the enum,
    the field table, the rules, the copy and the equality expand the X-macro. (A rule that
    ties two parameters, e.g. l_w < l_b, names them: that is the model's equations.)"""
    text = path.read_text(encoding="utf-8")
    for ident, field, vr, _ in header_rows(parameters.parameters_header()):
        hand = rf"^\s*CV_P_{ident},?\s*$|case\s+CV_P_{ident}\s*:|CV_P_{ident},\s*CV_P_"
        assert not re.search(hand, text, re.M), (path.name, ident)
        assert f"v[{vr}]" not in text, (path.name, vr)
        assert f"&a->{field}" not in text, (path.name, field)
        assert not re.search(rf"p->{field} = p?v\[", text), (path.name, field)


def test_a_rule_the_core_does_not_know_is_refused(monkeypatch):
    bounded = dataclasses.replace(SCALARS[0], name="carbody.odd", field="odd", maximum=5.0)
    monkeypatch.setattr(interface, "PARAMETERS", (*interface.PARAMETERS, bounded))
    with pytest.raises(ValueError, match=r"parameter carbody.odd: minimum .* maximum 5.0"):
        parameters.parameters_header()
