"""``icf reproduce``: the quick report made once, and checked against its own ``results.json``,
its figures, its provenance and the docs it links to; the committed full report's links."""

import contextlib
import importlib.util
import io
import json
import re
import subprocess
import time
from decimal import Decimal
from html.parser import HTMLParser
from pathlib import Path
from xml.etree import ElementTree

import pytest

import intuitive_control.reach as reach
from intuitive_control.checks import ConfigError
from intuitive_control.cli.main import main
from intuitive_control.reproduce import CHAPTERS, build_report
from intuitive_control.reproduce.comparison import COLUMNS
from intuitive_control.reproduce.differences import DIFFERENCES
from intuitive_control.reproduce.document import slug
from intuitive_control.reproduce.provenance import machine

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "docs" / "report"
#: The issue's limit for the quick report on 2 cores, in seconds.
QUICK_LIMIT = 180.0
#: A number as the report prints it, or the dash of a missing one.
TOKEN = re.compile(r"—|-?\d+(?:\.\d+)?(?:e[+-]?\d+)?")
#: Whether the reach extra (Hamilton-Jacobi tubes, Ch. 7) is installed.
HAS_REACH = all(importlib.util.find_spec(m) for m in ("jax", "hj_reachability", "skimage"))
#: Columns of the comparison tables that hold numbers of results.json.
CHECKED = {"seed": 1, "ours": 2, "truth": 3, "seed_error": 4, "our_error": 5, "ratio": 6}

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """The quick report, made once: its folder, exit status, wall time and printed lines."""
    out = tmp_path_factory.mktemp("reproduce")
    printed = io.StringIO()
    start = time.perf_counter()
    with contextlib.redirect_stdout(printed):
        status = main(["reproduce", "--quick", "--out", str(out)])
    wall = time.perf_counter() - start
    results = json.loads((out / "results.json").read_text(encoding="utf-8"))
    return out, status, wall, printed.getvalue(), results


def _flat(value) -> list:
    if isinstance(value, list):
        return [v for item in value for v in _flat(item)]
    return [value]


def _matches(cell: str, value) -> bool:
    """Whether the printed cell shows ``value`` (a dash for None) to its printed precision."""
    tokens, values = TOKEN.findall(cell), _flat(value)
    if len(tokens) != len(values):
        return False
    for token, v in zip(tokens, values, strict=True):
        if (token == "—") != (v is None):
            return False
        if v is not None:
            step = 0.5 * 10.0 ** Decimal(token).as_tuple().exponent
            if abs(float(token) - v) > step * (1 + 1e-9):
                return False
    return True


def _check_rows(rows: list[dict], cells_by_quantity: dict[str, list[str]]) -> list[str]:
    wrong = []
    for row in rows:
        cells = cells_by_quantity.get(row["quantity"])
        if cells is None:
            wrong.append(f"{row['quantity']}: not in the table")
            continue
        for key, column in CHECKED.items():
            if not _matches(cells[column], row[key]):
                wrong.append(f"{row['quantity']}: {key} shows {cells[column]!r}, not {row[key]}")
    return wrong


def _md_sections(text: str) -> dict[str, str]:
    parts = re.split(r"^## Chapter (\d+): .*$", text, flags=re.M)
    return {parts[i]: parts[i + 1] for i in range(1, len(parts) - 1, 2)}


def _md_rows(section: str) -> dict[str, list[str]]:
    rows = {}
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split(" | ")]
        if line.startswith("| ") and len(cells) == len(COLUMNS) and cells[0] != "quantity":
            rows[cells[0]] = cells
    return rows


class _ComparisonTables(HTMLParser):
    """The cells of the ``comparison`` tables of an HTML page (nested matrices as text)."""

    def __init__(self):
        super().__init__()
        self.tables, self.depth, self.inside, self.cell = [], 0, False, None

    def handle_starttag(self, tag, attrs):
        if tag == "table":
            self.depth += 1
            if self.depth == 1 and ("class", "comparison") in attrs:
                self.tables.append([])
                self.inside = True
        elif self.inside and self.depth == 1 and tag == "tr":
            self.tables[-1].append([])
        elif self.inside and self.depth == 1 and tag == "td":
            self.cell = []

    def handle_endtag(self, tag):
        if tag == "table":
            self.inside = self.inside and self.depth != 1
            self.depth -= 1
        elif self.inside and self.depth == 1 and tag == "td":
            self.tables[-1][-1].append(" ".join(self.cell))
            self.cell = None

    def handle_data(self, data):
        if self.cell is not None:
            self.cell.append(data)


def _svg_text(path: Path) -> set[str]:
    root = ElementTree.parse(path).getroot()
    return {el.text for el in root.iter("{http://www.w3.org/2000/svg}text") if el.text}


def _headings(doc: Path) -> set[str]:
    text = doc.read_text(encoding="utf-8")
    return {slug(m) for m in re.findall(r"^#+ (.*)$", text, flags=re.M)}


def test_the_quick_report_is_written_within_the_limit(quick):
    out, status, wall, printed, _ = quick
    assert status == 0
    assert wall < QUICK_LIMIT, f"the quick report took {wall:.0f} s"
    for name in ("index.html", "index.md", "results.json"):
        assert (out / name).is_file(), name
    for n in CHAPTERS:
        assert re.search(rf"^chapter {n} \(.*\): \d+\.\d s$", printed, flags=re.M), n
    assert re.search(r"^total: \d+\.\d s$", printed, flags=re.M)


def test_every_chapter_has_its_section_figures_and_table(quick):
    out, _, _, _, results = quick
    md = (out / "index.md").read_text(encoding="utf-8")
    page = (out / "index.html").read_text(encoding="utf-8")
    assert sorted(int(n) for n in results["chapters"]) == sorted(CHAPTERS)
    sections = _md_sections(md)
    for n, spec in CHAPTERS.items():
        heading = f"Chapter {n}: {spec.title}"
        assert f"## {heading}\n" in md
        assert f'<h2 id="{slug(heading)}">' in page
        chapter = results["chapters"][str(n)]
        if n == 7 and not HAS_REACH:  # the reach extra is missing: a note instead
            assert "reach" in chapter["skipped"] and not chapter["rows"]
            continue
        assert chapter["skipped"] is None, chapter["skipped"]
        assert chapter["rows"] and chapter["figures"]
        for difference in DIFFERENCES[n]:
            assert difference.text in sections[str(n)]


def test_the_markdown_tables_show_the_numbers_of_results_json(quick):
    out, _, _, _, results = quick
    sections = _md_sections((out / "index.md").read_text(encoding="utf-8"))
    wrong = []
    for n, chapter in results["chapters"].items():
        wrong += [f"Ch. {n}: {w}" for w in _check_rows(chapter["rows"], _md_rows(sections[n]))]
    assert not wrong, "\n".join(wrong)
    ours = [row["ours"] for c in results["chapters"].values() for row in c["rows"]]
    assert sum(v is not None for v in ours) >= 30  # the check above compared real numbers


def test_the_html_tables_show_the_numbers_of_results_json(quick):
    out, _, _, _, results = quick
    parser = _ComparisonTables()
    parser.feed((out / "index.html").read_text(encoding="utf-8"))
    chapters = [c for c in results["chapters"].values() if c["rows"]]
    assert len(parser.tables) == len(chapters)
    wrong = []
    for table, chapter in zip(parser.tables, chapters, strict=True):
        rows = {cells[0]: cells for cells in table if cells}
        wrong += _check_rows(chapter["rows"], rows)
    assert not wrong, "\n".join(wrong)


def test_the_table_check_can_fail():
    row = {"quantity": "q", "seed": 1.0, "ours": [[1.0, 2.0]], "truth": None}
    row |= {"seed_error": None, "our_error": 1e-8, "ratio": None}
    good = ["q", "1.0000", "[1.0000, 2.0000]", "—", "—", "1.00e-08", "—", "l. 1"]
    assert not _check_rows([row], {"q": good})
    for column, bad in ((2, "[1.0000, 2.0002]"), (2, "[1.0000]"), (5, "1.10e-08"), (3, "0")):
        cells = list(good)
        cells[column] = bad
        assert _check_rows([row], {"q": cells})


def test_figures_are_png_and_svg_with_axes_named_with_units(quick):
    out, _, _, _, results = quick
    labels = {
        "timeline": {"time [s]"},
        "states": {"time [s]"},
        "inputs": {"time [s]"},
        "reach_projection": {"v [ft/s]", "p [deg/s]", "r [deg/s]"},
        "K_scatter": {"K̂11 [V/rad]", "K̂12 [V/(rad/s)]"},
    }
    harrier = {
        "states": {"v [ft/s]", "p [deg/s]", "r [deg/s]", "phi [deg]"},
        "inputs": {"aileron [deg]", "rudder [deg]"},
    }
    helicopter = {"states": {"pitch [rad]", "pitch rate [rad/s]"}, "inputs": {"v1 [V]"}}
    for n, chapter in results["chapters"].items():
        for stem in chapter["figures"]:
            png, svg = out / f"{stem}.png", out / f"{stem}.svg"
            assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", png
            assert png.stat().st_size < 400_000 and svg.stat().st_size < 600_000, stem
            text = _svg_text(svg)
            name = Path(stem).name
            expected = set(labels.get(name, ()))
            expected |= (harrier if n in "345" else helicopter if n == "8" else {}).get(name, set())
            assert expected <= text, f"{stem}: {expected - text} missing"
            if not name.startswith("P_error"):  # iteration counts have no unit
                assert any(re.search(r"\[.+\]", t) for t in text), f"{stem}: no unit"


def test_the_provenance_names_the_commit_and_the_machine(quick):
    out, _, _, _, results = quick
    prov = results["provenance"]
    try:
        head = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True, check=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        head = "unknown"
    assert prov["commit"] == head
    assert prov["settings"]["quick"] is True and prov["settings"]["sweep_runs_per_setting"] == 1
    assert prov["machine"]["platform"] == machine()["platform"]
    md = (out / "index.md").read_text(encoding="utf-8")
    assert head in md and machine()["platform"] in md
    assert f"| CPUs | {machine()['cpu_count']} |" in md
    for name in ("index.md", "index.html", "results.json"):
        text = (out / name).read_text(encoding="utf-8")
        assert str(out) not in text and str(ROOT) not in text, name


def test_every_difference_links_a_section_of_the_docs():
    for n, differences in DIFFERENCES.items():
        assert n in CHAPTERS and differences
        for d in differences:
            assert slug(d.section) in _headings(ROOT / d.doc), (d.doc, d.section)


@pytest.mark.skipif(not (COMMITTED / "index.md").is_file(), reason="no committed report")
def test_the_committed_report_is_the_full_one_and_its_links_resolve():
    results = json.loads((COMMITTED / "results.json").read_text(encoding="utf-8"))
    assert results["provenance"]["settings"]["quick"] is False
    assert results["command"] == "icf reproduce --out docs/report"
    md = (COMMITTED / "index.md").read_text(encoding="utf-8")
    for target in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", md):
        assert (COMMITTED / target).is_file(), target
    for target, anchor in re.findall(r"\]\(([^)#]+\.md)#([^)]+)\)", md):
        assert anchor in _headings(COMMITTED / target), (target, anchor)
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "icf reproduce --out docs/report" in readme and "docs/report/index.md" in readme


def test_the_reach_chapter_without_its_extra_is_skipped_with_a_note(tmp_path, monkeypatch):
    def missing(*args, **kwargs):
        raise ImportError(
            "reach tubes need the reach extra: pip install 'intuitive-control[reach]'"
        )

    monkeypatch.setattr(reach, "compare_models", missing)
    results = build_report(tmp_path, quick=True, only=[7], log=lambda line: None)
    assert "pip install" in results["chapters"]["7"]["skipped"]
    assert not results["chapters"]["7"]["rows"]
    assert "Skipped: reach tubes need the reach extra" in (tmp_path / "index.md").read_text()


def test_an_unknown_chapter_is_refused(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["reproduce", "--only", "9", "--out", str(tmp_path)])
    assert exc.value.code == 2 and "invalid choice" in capsys.readouterr().err
    with pytest.raises(ConfigError, match="chapters"):
        build_report(tmp_path, only=[2], log=lambda line: None)
