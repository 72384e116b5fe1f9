"""Splits are data: bodies follow from the cut joints, and an over-constrained split is refused."""

from __future__ import annotations

import pytest

from hybridlab.errors import ConfigError
from hybridlab.mechanics.splits import SPLITS, Cut, Split, _validate


def test_bodies_of_each_split() -> None:
    assert SPLITS["RS"].bodies() == [("support", "cabin", "boom")]
    assert SPLITS["HS1"].bodies() == [("support",), ("cabin", "boom")]
    assert SPLITS["HS2"].bodies() == [("support", "cabin"), ("boom",)]
    assert SPLITS["HS3"].bodies() == [("support",), ("cabin",), ("boom",)]


def test_literal_eq_157_is_over_constrained() -> None:
    """Six prescribed channels on the three-dof rigid cabin (paper-notes N7) cannot be imposed."""
    literal = Split(
        "HS3-literal", (Cut("base", "downstream"), Cut("boom", "upstream")), frozenset({"cabin"}), ""
    )
    with pytest.raises(ConfigError, match="body cabin has 3 dof but 6 driven channels"):
        _validate(literal)


def test_a_body_cannot_mix_sides() -> None:
    bad = Split("X", (Cut("base", "downstream"),), frozenset({"cabin"}), "")
    with pytest.raises(ConfigError, match="mixes physical and computational"):
        _validate(bad)
