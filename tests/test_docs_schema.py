"""docs/description.md documents every key the description readers accept and every field of
model.json: a key added to the schema without its line in the reference fails here."""

from __future__ import annotations

import dataclasses
import re

from conftest import ROOT
from coopgen_derive.describe import cell, schema
from coopgen_derive.describe.urdf_reference import REFERENCE_KEYS

from coopgen import schema as model_schema

DOC = (ROOT / "docs" / "description.md").read_text()


def _section(title: str) -> str:
    start = DOC.index(f"## {title}")
    end = DOC.find("\n## ", start + 1)
    return DOC[start : end if end > 0 else None]


def _documented(text: str) -> set[str]:
    """Every `key` in the table rows (first cells) and the inline lists of a section."""
    return set(re.findall(r"`([A-Za-z_][A-Za-z0-9_.]*)`", text))


def test_every_arm_key_is_documented() -> None:
    arm = _documented(_section("An arm"))
    keys = set(schema.ARM_KEYS) | set(schema.LINK_KEYS) | set(schema.TOOL_KEYS) | set(schema.IK_KEYS)
    keys |= {f"joint.{k}" if f"joint.{k}" in arm else k for k in schema.JOINT_KEYS}
    keys |= set(schema.JOINT_LIMIT_KEYS) - {"lower", "upper", "velocity", "effort"}  # in one cell
    assert keys - arm == set(), f"undocumented arm keys: {sorted(keys - arm)}"
    for limit in schema.JOINT_LIMIT_KEYS:
        assert limit in _section("An arm")
    assert set(schema.PARAMETER_KEYS) <= set(re.findall(r"`(\w+)`", _section("An arm")))


def test_every_cooperative_and_reference_key_is_documented() -> None:
    coop = _section("A cooperative system")
    for key in (*schema.COOPERATIVE_KEYS, *schema.ARM_ENTRY_KEYS, *schema.OBJECT_KEYS, *schema.GRASP_KEYS):
        assert f"`{key}`" in coop or f"{key} =" in coop or f"`{key}" in coop, key
    ref = _section("A URDF in an installed package")
    for key in REFERENCE_KEYS:
        assert f"`{key}`" in ref or f"`{key}`, " in ref, key


def test_every_cell_key_is_documented() -> None:
    text = _documented(_section("Two real arms carrying one object"))
    keys = {*cell.CELL_KEYS, *cell.CELL_ARM_KEYS, *cell.CELL_OBJECT_KEYS, *cell.CELL_GRASP_KEYS}
    assert keys - text == set(), f"undocumented cell keys: {sorted(keys - text)}"


def test_every_model_json_field_is_documented() -> None:
    text = _section("What a system folder holds")
    fields = {f.name for f in dataclasses.fields(model_schema.SystemInfo)}
    for cls in (
        model_schema.JointInfo,
        model_schema.CInfo,
        model_schema.BaseParameterInfo,
        model_schema.CooperativeInfo,
        model_schema.CellInfo,
        model_schema.CellArmInfo,
        model_schema.CellGraspInfo,
        model_schema.CellObjectInfo,
    ):
        fields |= {f.name for f in dataclasses.fields(cls)}
    missing = sorted(f for f in fields if f"`{f}`" not in text)
    assert not missing, f"model.json fields not in docs/description.md: {missing}"
