"""The layering rule, read from the source: ``maps`` imports no other topo-nav code,
``planners`` only ``maps`` (DESIGN §3; ARCHITECTURE.md). Middleware is covered by
``test_imports.py``."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ALLOWED = {
    "maps": {"topo_nav.maps"},
    "planners": {"topo_nav.maps", "topo_nav.planners"},
}


def _topo_nav_imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("topo_nav")}
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("topo_nav"):
            found.add(str(node.module))
    return found


@pytest.mark.parametrize("folder", sorted(ALLOWED))
def test_lower_layers_import_only_what_lies_below_them(folder: str) -> None:
    files = sorted((ROOT / folder).rglob("*.py"))
    assert files
    bad = {}
    for f in files:
        wrong = {
            m
            for m in _topo_nav_imports(f)
            if not any(m == ok or m.startswith(ok + ".") for ok in ALLOWED[folder])
        }
        if wrong:
            bad[str(f.relative_to(ROOT))] = sorted(wrong)
    assert bad == {}, f"{folder}/ imports above its layer: {bad}"


def test_the_rule_sees_an_import_above_the_layer(tmp_path: Path) -> None:
    f = tmp_path / "m.py"
    f.write_text("from topo_nav.mapping import GlobalMapper\nimport topo_nav.maps.io\n")
    assert _topo_nav_imports(f) == {"topo_nav.mapping", "topo_nav.maps.io"}
