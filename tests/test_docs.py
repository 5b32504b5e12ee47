"""Meta-tests: every public object is documented, and every parameter of it is named in its
docstring (numpydoc ``Parameters`` / ``Attributes``); the README's test command is CI's."""

import importlib
import inspect
import pkgutil
import re
from pathlib import Path

import pytest

import intuitive_control

MODULES = sorted(
    m.name.removeprefix("intuitive_control.")
    for m in pkgutil.walk_packages(intuitive_control.__path__, "intuitive_control.")
)
ROOT = Path(__file__).resolve().parents[1]


def _public(module):
    names = getattr(module, "__all__", None)
    if names is None:
        names = [n for n in vars(module) if not n.startswith("_")]
    for name in names:
        obj = getattr(module, name)
        if (inspect.isfunction(obj) or inspect.isclass(obj)) and obj.__module__ == module.__name__:
            yield name, obj


def _documented_names(doc: str) -> set[str]:
    names = set()
    for line in doc.splitlines():
        m = re.match(r"^\s{0,8}([A-Za-z_][\w, *]*?)\s*:(?:\s|$)", line)
        if m:
            names.update(p.strip().lstrip("*") for p in m.group(1).split(","))
    return names


@pytest.mark.parametrize("modname", MODULES)
def test_public_objects_document_their_parameters(modname):
    module = importlib.import_module(f"intuitive_control.{modname}")
    assert module.__doc__, f"module {modname} has no docstring"
    missing = []
    for name, obj in _public(module):
        doc = inspect.getdoc(obj) or ""
        if not doc:
            missing.append(f"{name}: no docstring")
            continue
        target = obj.__init__ if inspect.isclass(obj) else obj
        try:
            params = inspect.signature(target).parameters
        except (TypeError, ValueError):
            continue
        documented = _documented_names(doc)
        for p in params.values():
            if p.name in ("self", "cls") or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
                continue
            if p.name not in documented:
                missing.append(f"{name}: parameter '{p.name}' not documented")
    assert not missing, "\n".join(missing)


def test_ci_runs_the_readme_test_command():
    readme = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```bash\n(.*?)\n```", readme, flags=re.S)
    quick = [b.strip() for b in blocks[:2]]
    assert len(quick) == 2 and "icf run harrier-unknown-ab" in quick[0]
    assert "pytest" in quick[1]
    assert quick[1] in (ROOT / ".ci" / "run").read_text()
