"""Run mypy on the installed layout of topo-nav, its tests and its tools scripts.

``maps/``, ``planners/`` and ``bridges/`` import as ``topo_nav.maps`` and so on
through setuptools' ``package-dir`` mapping. mypy cannot follow the import hook an
editable install uses for such a mapping, so this script builds the same layout as a
tree of symbolic links under ``build/typecheck`` (put first on ``MYPYPATH``) and runs
mypy three times, each with the settings in ``pyproject.toml``:

1. the package, ``-p topo_nav``, in that tree;
2. the tests, ``-p tests``, from the repository root: ``tests`` itself is found through
   the working directory, every ``topo_nav...`` import it makes resolves to the tree,
   and ``tools/`` is on ``MYPYPATH`` too for the tests that import a script;
3. the scripts in ``tools/``, given as files.

The exit status is non-zero when any of the three reports an error.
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


def mypy(env: dict[str, str], *targets: str) -> int:
    cmd = [sys.executable, "-m", "mypy", "--config-file", str(ROOT / "pyproject.toml"), *targets]
    print("$ mypy " + " ".join(targets), flush=True)
    return subprocess.call(cmd, cwd=ROOT, env=env)


def main() -> int:
    tree = build_tree()
    env = dict(os.environ, MYPYPATH=os.pathsep.join([str(tree), str(ROOT / "tools")]))
    scripts = [str(path.relative_to(ROOT)) for path in sorted((ROOT / "tools").glob("*.py"))]
    status = [
        mypy(env, "-p", "topo_nav"),
        mypy(env, "-p", "tests"),
        mypy(env, *scripts),
    ]
    return next((code for code in status if code != 0), 0)


if __name__ == "__main__":
    raise SystemExit(main())
