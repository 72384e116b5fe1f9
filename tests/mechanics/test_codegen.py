"""The generated code is what `hybridlab derive` produces from the symbolic model, byte for byte."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

pytest.importorskip("sympy")

from hybridlab.mechanics.derive import GENERATED, generate


def test_regenerating_gives_the_committed_code() -> None:
    files = generate()
    on_disk = {p.name for p in Path(GENERATED).glob("*.py")}
    assert on_disk == set(files)
    for name, text in files.items():
        assert (Path(GENERATED) / name).read_text() == text, f"{name} is stale: run `hybridlab derive`"


def test_no_solver_or_node_imports_sympy() -> None:
    root = Path(GENERATED).parents[1]
    allowed = {"substructures.py", "derive.py"}
    for path in root.rglob("*.py"):
        if path.name in allowed or ".venv" in path.parts or "tests" in path.parts:
            continue
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import | ast.ImportFrom):
                mods = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
                assert not any(m.split(".")[0] == "sympy" for m in mods), f"{path} imports sympy"
