"""The layer contract of `[tool.hybridlab.layers]` in pyproject.toml, checked on every module's imports.

A module may import from its own layer's package and from the layers below it, never from a layer above
or from an independent sibling of its layer (names joined by " | "). Every module belongs to a layer,
so a new package must be placed in the order before it can import anything. Imports made inside a
function count as much as those at the top (they are how a cycle hides); each one says why it is there
(`lazy:` in a comment on its line or the line above), which only start-up time justifies.
"""

from __future__ import annotations

import ast
import tomllib
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: package modules outside every layer: the root (it only chooses numba's cache folder) and containers
CONTAINERS = ("hybridlab", "hybridlab.nodes")


@dataclass(frozen=True)
class Import:
    importer: str  # dotted module name
    imported: str  # the hybridlab module (or package) it names
    line: int
    local: bool  # made inside a function
    says_why: bool  # a `lazy:` comment on its line or the one above


def _pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def modules() -> dict[str, Path]:
    """Every module of the installed packages, by dotted name, from the package-dir mapping."""
    found: dict[str, Path] = {}
    dirs = _pyproject()["tool"]["setuptools"]["package-dir"]
    for package, folder in dirs.items():
        for path in sorted((ROOT / folder).glob("*.py")):
            found[package if path.stem == "__init__" else f"{package}.{path.stem}"] = path
    return found


def imports_of(name: str, path: Path, known: set[str]) -> list[Import]:
    """The hybridlab imports of one module; `from P import m` names the module P.m when there is one."""
    source = path.read_text()
    lines = source.splitlines()
    tree = ast.parse(source)
    local_lines = {
        n.lineno
        for f in ast.walk(tree)
        if isinstance(f, ast.FunctionDef | ast.AsyncFunctionDef)
        for n in ast.walk(f)
        if isinstance(n, ast.Import | ast.ImportFrom)
    }
    found = []
    for node in ast.walk(tree):
        targets: list[str] = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            targets = [
                f"{node.module}.{a.name}" if f"{node.module}.{a.name}" in known else node.module
                for a in node.names
            ]
        else:
            continue
        said = _says_why(lines, node.lineno)
        for t in targets:
            if t == "hybridlab" or t.startswith("hybridlab."):
                found.append(Import(name, t, node.lineno, node.lineno in local_lines, said))
    return found


def _says_why(lines: list[str], lineno: int) -> bool:
    """A `lazy:` comment on the import's line, or above it: on the comment line that heads the block of
    imports it belongs to (the lines between are imports, their continuations, or comments)."""
    i = lineno - 1
    if "lazy:" in lines[i]:
        return True
    while i > 0:
        i -= 1
        text = lines[i].strip()
        if "lazy:" in text:
            return True
        if not (text.startswith(("from ", "import ", ")", "#")) or text.endswith((",", "("))):
            return False
    return False


def layer_of(module: str, order: list[list[str]]) -> tuple[int, str] | None:
    """(index of the layer, the package of it) holding `module`, by the longest matching package."""
    best: tuple[int, str] | None = None
    for i, layer in enumerate(order):
        for package in layer:
            if (module == package or module.startswith(package + ".")) and (
                best is None or len(package) > len(best[1])
            ):
                best = (i, package)
    return best


def violations(found: list[Import], order: list[list[str]]) -> list[str]:
    """Each import that goes up the layers or across independent siblings, one line each."""
    bad = []
    for imp in found:
        src, dst = layer_of(imp.importer, order), layer_of(imp.imported, order)
        if src is None or dst is None:
            continue  # an unlayered importer is reported by the test of the layout; the root is free
        if dst[0] < src[0] or (dst[0] == src[0] and dst[1] != src[1]):
            bad.append(f"{imp.importer}:{imp.line} imports {imp.imported} ({dst[1]} is not below {src[1]})")
    return bad


def _order() -> list[list[str]]:
    return [
        [p.strip() for p in layer.split("|")]
        for layer in _pyproject()["tool"]["hybridlab"]["layers"]["order"]
    ]


def _all_imports() -> list[Import]:
    found = modules()
    return [imp for name, path in found.items() for imp in imports_of(name, path, set(found))]


def test_every_module_belongs_to_a_layer() -> None:
    order = _order()
    unplaced = [m for m in modules() if m not in CONTAINERS and layer_of(m, order) is None]
    assert unplaced == [], f"modules in no layer of [tool.hybridlab.layers]: {unplaced}"


def test_every_import_goes_down_the_layers() -> None:
    bad = violations(_all_imports(), _order())
    assert bad == [], "imports against the layers:\n" + "\n".join(bad)


def test_every_function_local_import_says_why() -> None:
    silent = [f"{i.importer}:{i.line} {i.imported}" for i in _all_imports() if i.local and not i.says_why]
    assert silent == [], "function-local imports without a `lazy:` reason:\n" + "\n".join(silent)


def test_an_import_up_the_layers_or_across_siblings_is_reported() -> None:
    order = [["hybridlab.cli"], ["hybridlab.nodes.roles"], ["hybridlab.interface", "hybridlab.jsonfile"]]
    found = [
        Import("hybridlab.cli.main", "hybridlab.nodes.roles.actuator", 3, False, False),  # down: allowed
        Import("hybridlab.nodes.roles.base", "hybridlab.nodes.roles.plan", 4, False, False),  # same package
        Import("hybridlab.nodes.roles.actuator", "hybridlab.cli.main", 5, True, True),  # up
        Import("hybridlab.interface.codec", "hybridlab.jsonfile", 6, False, False),  # across siblings
    ]
    assert violations(found, order) == [
        "hybridlab.nodes.roles.actuator:5 imports hybridlab.cli.main (hybridlab.cli is not below "
        "hybridlab.nodes.roles)",
        "hybridlab.interface.codec:6 imports hybridlab.jsonfile (hybridlab.jsonfile is not below "
        "hybridlab.interface)",
    ]


def test_imports_are_read_at_the_top_inside_functions_and_as_from_package_import_module(
    tmp_path: Path,
) -> None:
    path = tmp_path / "m.py"
    path.write_text(
        "from hybridlab.config import run\n"
        "import numpy\n"
        "def f():\n"
        "    # lazy: the solver's import costs start-up time\n"
        "    from hybridlab.analysis.monolithic import solve\n"
        "    import hybridlab.view.rerun_view\n"
        "def g():\n"
        "    x = 1\n"
        "    import hybridlab.view.rerun_live\n"
    )
    known = {"hybridlab.config.run", "hybridlab.analysis.monolithic", "hybridlab.view.rerun_view"}
    assert sorted(imports_of("hybridlab.x.m", path, known), key=lambda i: i.line) == [
        Import("hybridlab.x.m", "hybridlab.config.run", 1, False, False),
        Import("hybridlab.x.m", "hybridlab.analysis.monolithic", 5, True, True),
        Import("hybridlab.x.m", "hybridlab.view.rerun_view", 6, True, True),  # the block's comment
        Import("hybridlab.x.m", "hybridlab.view.rerun_live", 9, True, False),
    ]
