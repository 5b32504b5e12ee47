"""Meta-tests of the package's layout: modules and classes stay small enough to read, and each
package imports only from those above it in README's "Layout" table (so ``method/``, the
algorithm, imports nothing from the simulation, the configuration, the truth or the reports).
"""

import ast
import re
from pathlib import Path

import pytest

import intuitive_control

PACKAGE = Path(intuitive_control.__file__).resolve().parent
ROOT = Path(__file__).resolve().parents[1]
MODULES = sorted(PACKAGE.rglob("*.py"))

MAX_MODULE_LINES = 500
MAX_CLASS_LINES = 300


def _name(path: Path) -> str:
    return path.relative_to(PACKAGE).as_posix()


def _layers() -> dict[str, int]:
    """Each package of README's "Layout" table with its row, lowest layer first."""
    readme = (ROOT / "README.md").read_text()
    section = readme.split("\n## Layout\n", 1)[1].split("\n## ", 1)[0]
    rows = [
        re.findall(r"`([a-z_]+)/?`", line.split("|")[1])
        for line in section.splitlines()
        if line.startswith("| `")
    ]
    return {name: row for row, names in enumerate(rows) for name in names}


def _imports(path: Path):
    """``(package, line)`` of every import of another package of ``intuitive_control``."""
    own = ["intuitive_control", *path.relative_to(PACKAGE).parent.parts]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            base = own[: len(own) - node.level + 1] if node.level else []
            names = base + (node.module.split(".") if node.module else [])
            targets = [names] if node.module else [names + [a.name] for a in node.names]
        elif isinstance(node, ast.Import):
            targets = [a.name.split(".") for a in node.names]
        else:
            continue
        for names in targets:
            if names[0] == "intuitive_control" and len(names) > 1:
                yield names[1], node.lineno


def test_every_module_is_within_the_line_limit():
    over = {
        _name(p): n for p in MODULES if (n := len(p.read_text().splitlines())) > MAX_MODULE_LINES
    }
    assert not over, f"modules over {MAX_MODULE_LINES} lines: {over}"


def test_every_class_is_within_the_line_limit():
    over = []
    for path in MODULES:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef):
                first = min([node.lineno] + [d.lineno for d in node.decorator_list])
                if node.end_lineno - first + 1 > MAX_CLASS_LINES:
                    over.append(f"{_name(path)}:{node.name} ({node.end_lineno - first + 1})")
    assert not over, f"classes over {MAX_CLASS_LINES} lines: {over}"


def test_the_layout_table_names_every_package():
    layers = _layers()
    packages = {p.relative_to(PACKAGE).parts[0].removesuffix(".py") for p in MODULES}
    assert packages - {"__init__", "__main__"} == set(layers)
    assert layers["method"] < min(layers[p] for p in ("plants", "sim", "config", "evaluation"))


@pytest.mark.parametrize("path", MODULES, ids=_name)
def test_modules_import_only_from_lower_layers(path):
    """A package imports from those above it in the table (or its own row); the version
    string of the top-level package may be read from anywhere."""
    layers = _layers()
    own = path.relative_to(PACKAGE).parts[0].removesuffix(".py")
    if own in ("__init__", "__main__"):
        return
    wrong = [
        f"line {line}: {target}"
        for target, line in _imports(path)
        if target != "__version__" and layers[target] > layers[own]
    ]
    assert not wrong, f"{_name(path)} imports from higher layers: {wrong}"
