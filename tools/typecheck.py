"""Run mypy on the installed layout of topo-nav.

``maps/``, ``planners/`` and ``bridges/`` import as ``topo_nav.maps`` and so on
through setuptools' ``package-dir`` mapping. mypy cannot follow the import hook an
editable install uses for such a mapping, so this script builds the same layout as a
tree of symbolic links under ``build/typecheck`` and checks the package in that tree
(the tests are linted by ruff, not type-checked).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MAPPED = {"maps": "maps", "planners": "planners", "bridges": "bridges"}


def build_tree() -> Path:
    tree = ROOT / "build" / "typecheck"
    pkg = tree / "topo_nav"
    if tree.exists():
        shutil.rmtree(tree)
    pkg.mkdir(parents=True)
    for entry in (ROOT / "topo_nav").iterdir():
        if entry.name == "__pycache__":
            continue
        os.symlink(entry, pkg / entry.name)
    for name, folder in MAPPED.items():
        os.symlink(ROOT / folder, pkg / name)
    return tree


def main() -> int:
    tree = build_tree()
    env = dict(os.environ, MYPYPATH=str(tree))
    cmd = [
        sys.executable,
        "-m",
        "mypy",
        "--config-file",
        str(ROOT / "pyproject.toml"),
        "-p",
        "topo_nav",
    ]
    return subprocess.call(cmd, cwd=ROOT, env=env)


if __name__ == "__main__":
    raise SystemExit(main())
