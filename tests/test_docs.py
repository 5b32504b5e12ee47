"""Meta-tests: every public object is documented, and every parameter of it is named in its
docstring (numpydoc ``Parameters`` / ``Attributes``); the names of the documentation site's API
reference document every parameter in their ``Parameters`` section and are all on its pages;
the README's test and documentation commands are CI's."""

import dataclasses
import enum
import importlib
import inspect
import itertools
import json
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


# --- The API reference of the documentation site (docs/api/, README "Documentation") -------

#: The modules whose ``__all__`` the site's API reference documents, and the interoperability
#: modules of ``sim`` that it documents beside them (docs/api/interop.rst).
API_MODULES = (
    "intuitive_control",
    "intuitive_control.realtime",
    "intuitive_control.sim",
    "intuitive_control.reach",
    "intuitive_control.sim.statespace",
    "intuitive_control.sim.adapters",
    "intuitive_control.sim.environment",
)
SECTION_TITLES = {
    "Parameters", "Other Parameters", "Returns", "Yields", "Receives", "Raises", "Warns",
    "Warnings", "Attributes", "Methods", "See Also", "Notes", "References", "Examples",
}  # fmt: skip


def _sections(doc: str) -> dict[str, list[str]]:
    """The numpydoc sections of a cleaned docstring: title -> its lines."""
    lines = doc.splitlines()
    sections, current = {}, None
    for i, line in enumerate(lines):
        if line.strip() in SECTION_TITLES and i + 1 < len(lines):
            if re.fullmatch(r"\s*-{3,}\s*", lines[i + 1]):
                current = sections.setdefault(line.strip(), [])
                continue
        if current is not None and not re.fullmatch(r"\s*-{3,}\s*", line):
            current.append(line)
    return sections


def _section_names(lines: list[str]) -> set[str]:
    """Names of the entries of a numpydoc parameter list (``a, b : type`` gives both)."""
    names = set()
    for line in lines:
        if line and not line[0].isspace():
            head = line.split(" :", 1)[0].split(":", 1)[0]
            names.update(n.strip().lstrip("*") for n in head.split(","))
    return names


def _undocumented_parameters(label, target, docs, *, attributes_too=False):
    """Parameters of ``target``'s signature missing from the Parameters sections of ``docs``."""
    try:
        params = inspect.signature(target).parameters.values()
    except (TypeError, ValueError):
        return []
    documented = set()
    for doc in docs:
        sections = _sections(doc)
        titles = ["Parameters", "Other Parameters"] + (["Attributes"] if attributes_too else [])
        for title in titles:
            documented |= _section_names(sections.get(title, []))
    return [
        f"{label}: parameter '{p.name}' not in its docstring's Parameters section"
        for p in params
        if p.name not in ("self", "cls")
        and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)
        and p.name not in documented
    ]


def _constant_has_doc_comment(name, obj, module) -> bool:
    """A constant is documented by a ``#:`` comment above its assignment, in the module of the
    package that defines it (what autodoc shows)."""
    submodules = pkgutil.iter_modules(getattr(module, "__path__", []), module.__name__ + ".")
    imported = (importlib.import_module(m.name) for m in submodules)  # only as far as needed
    for candidate in itertools.chain([module], imported):
        if getattr(candidate, name, None) is not obj or not getattr(candidate, "__file__", None):
            continue
        lines = Path(candidate.__file__).read_text().splitlines()
        for i, line in enumerate(lines):
            if re.match(rf"{re.escape(name)}\s*(:[^=]*)?=", line):
                return i > 0 and lines[i - 1].startswith("#:")
    return False


def _api_problems(modname: str) -> list[str]:
    module = importlib.import_module(modname)
    problems = []
    for name in module.__all__:
        obj = getattr(module, name)
        label = f"{modname}.{name}"
        if not (inspect.isclass(obj) or inspect.isfunction(obj)):
            if not _constant_has_doc_comment(name, obj, module):
                problems.append(f"{label}: no '#:' comment at its assignment")
            continue
        doc = inspect.getdoc(obj)
        if not doc:
            problems.append(f"{label}: no docstring")
            continue
        if inspect.isfunction(obj):
            problems += _undocumented_parameters(label, obj, [doc])
            continue
        if not issubclass(obj, (enum.Enum, BaseException)):
            init_doc = inspect.getdoc(vars(obj)["__init__"]) if "__init__" in vars(obj) else ""
            problems += _undocumented_parameters(
                label,
                obj,
                [doc, init_doc or ""],
                # a dataclass's fields are its constructor's parameters: a record that the
                # library returns (LoopStats, SimulationResult) lists them as Attributes
                attributes_too=dataclasses.is_dataclass(obj),
            )
        for attr, value in vars(obj).items():
            if attr.startswith("_"):
                continue
            function = value.__func__ if isinstance(value, staticmethod | classmethod) else value
            if isinstance(value, property):
                if not inspect.getdoc(value):
                    problems.append(f"{label}.{attr}: property without a docstring")
            elif inspect.isfunction(function):
                method_doc = inspect.getdoc(function)
                if not method_doc:
                    problems.append(f"{label}.{attr}: no docstring")
                else:
                    problems += _undocumented_parameters(f"{label}.{attr}", function, [method_doc])
    return problems


@pytest.mark.parametrize("modname", API_MODULES)
def test_public_names_document_every_parameter(modname):
    """Every name of the ``__all__`` has a docstring (a constant a ``#:`` comment), and every
    parameter of each public function, method and class constructor is an entry of its
    numpydoc ``Parameters`` section: the API reference is generated from them."""
    problems = _api_problems(modname)
    assert not problems, "\n".join(problems)


def _api_page_entries() -> set[str]:
    """Fully qualified names listed by the autosummary tables of docs/api/*.rst."""
    entries = set()
    for page in sorted((ROOT / "docs" / "api").glob("*.rst")):
        current = None
        in_table = False
        for line in page.read_text().splitlines():
            if m := re.match(r"\.\. currentmodule:: (\S+)", line):
                current = m.group(1)
            if line.startswith(".. "):
                in_table = line.startswith(".. autosummary::")
                continue
            if in_table and re.match(r"^   [~\w]", line) and not line.strip().startswith(":"):
                entry = line.strip().lstrip("~")
                entries.add(entry)
                if current:
                    entries.add(f"{current}.{entry}")
            elif in_table and line and not line.startswith(" "):
                in_table = False
    return entries


def test_api_pages_list_every_public_name():
    entries = _api_page_entries()
    missing = []
    for modname in API_MODULES:
        module = importlib.import_module(modname)
        for name in module.__all__:
            obj = getattr(module, name)
            home = getattr(obj, "__module__", None) if inspect.isclass(obj) else None
            names = {f"{modname}.{name}"}
            if modname == "intuitive_control":  # also served from realtime, sim or reach
                names |= {f"intuitive_control.{sub}.{name}" for sub in ("realtime", "sim", "reach")}
            if not names & entries:
                missing.append(f"{modname}.{name} (defined in {home or modname})")
    assert not missing, "not on any page of docs/api/:\n" + "\n".join(missing)


def test_tutorials_are_committed_without_outputs():
    notebooks = sorted((ROOT / "docs" / "tutorials").glob("*.ipynb"))
    assert len(notebooks) >= 2
    for path in notebooks:
        cells = json.loads(path.read_text())["cells"]
        with_output = [
            i
            for i, cell in enumerate(cells)
            if cell["cell_type"] == "code" and (cell.get("outputs") or cell.get("execution_count"))
        ]
        assert not with_output, f"{path.name}: cells {with_output} have outputs"


def test_ci_builds_the_site_with_the_readme_command():
    readme = (ROOT / "README.md").read_text()
    section = readme.split("## Documentation", 1)[1].split("\n## ", 1)[0]
    command = re.search(r"```bash\n(.*?)\n```", section, flags=re.S).group(1).strip()
    assert "sphinx-build -E -W --keep-going" in command
    assert command in (ROOT / ".ci" / "run").read_text()
