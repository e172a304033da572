"""The rules that keep the docs true (issue 24 item 4), as checks that fail when a rule is broken.

- the README stays a front page (at most 150 lines);
- a reference doc (docs/*.md) describes one part in at most about 300 lines; dated logs go to
  docs/journal/, which is exempt;
- no file of the repository points outside it (at the session's shared folder beside the checkout), and the
  docs cite docs/paper.md, not the outside reading notes;
- every relative Markdown link in the README and docs/ names a file that exists;
- every generated-table block sits in a file tools/results_tables.py renders, so none goes stale unseen;
- bench/ holds benchmarks only: each script there is run by ``make bench`` (bench/run_benchmarks.py) or
  says in its first docstring line that it is a benchmark, or is the runner itself;
- ``make bench``'s target check says "met" or "missed" for every target, from a benchmark's JSON.
"""
from __future__ import annotations

import ast
import importlib.util
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# Spelled in two parts so that this file does not contain the pointer it looks for.
OUTSIDE = "../" + "shared"
README_MAX_LINES = 150
REFERENCE_MAX_LINES = 300


def _load(name: str, path: Path):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module   # a dataclass looks its module up there
    spec.loader.exec_module(module)
    return module


def _tracked() -> list[str]:
    """The repository's files: git's list, or (a copy without .git) every file outside the build folders."""
    listed = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True)
    if listed.returncode == 0 and listed.stdout.strip():
        return listed.stdout.split()
    skip = {".git", ".venv", "build", "install", "log", "out", "__pycache__", ".pytest_cache"}
    return [str(p.relative_to(ROOT)) for p in ROOT.rglob("*")
            if p.is_file() and not skip.intersection(p.relative_to(ROOT).parts)]


def reference_docs(root: Path = ROOT) -> list[Path]:
    return sorted((root / "docs").glob("*.md"))


def markdown_files(root: Path = ROOT) -> list[Path]:
    return [root / "README.md", *sorted((root / "docs").rglob("*.md"))]


LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


def broken_links(path: Path) -> list[str]:
    """The relative link targets in ``path`` (a Markdown file) that name no existing file or folder."""
    bad = []
    text = re.sub(r"```.*?```", "", path.read_text(), flags=re.S)   # no links inside code blocks
    for target in LINK.findall(text):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target) or target.startswith("#"):
            continue   # a URL or an anchor in the same page
        file_part = target.split("#", 1)[0]
        if not (path.parent / file_part).exists():
            bad.append(target)
    return bad


def outside_pointers(paths: list[str], root: Path = ROOT) -> list[str]:
    hits = []
    for name in paths:
        path = root / name
        if not path.is_file() or path.suffix in {".png", ".mcap", ".parquet", ".npz"}:
            continue
        try:
            text = path.read_text()
        except UnicodeDecodeError:
            continue
        if OUTSIDE in text:
            hits.append(name)
    return hits


def non_benchmarks(bench_dir: Path, listed: set[str]) -> list[str]:
    """Scripts in ``bench_dir`` that are neither run by run_benchmarks.py nor say they are a benchmark."""
    out = []
    for path in sorted(bench_dir.glob("*.py")):
        if path.name == "run_benchmarks.py" or path.name in listed:
            continue
        doc = ast.get_docstring(ast.parse(path.read_text())) or ""
        if "benchmark" not in doc.split("\n", 1)[0].lower():
            out.append(path.name)
    for path in sorted(bench_dir.iterdir()):
        if path.is_file() and path.suffix != ".py":
            out.append(path.name)
    return out


def test_the_readme_is_a_front_page():
    lines = len((ROOT / "README.md").read_text().splitlines())
    assert lines <= README_MAX_LINES, f"README.md has {lines} lines (at most {README_MAX_LINES})"


@pytest.mark.parametrize("path", reference_docs(), ids=lambda p: p.name)
def test_each_reference_doc_is_one_part_of_at_most_about_300_lines(path):
    lines = len(path.read_text().splitlines())
    assert lines <= REFERENCE_MAX_LINES, (f"{path.name} has {lines} lines: split it by part, and move dated "
                                          "measurements to docs/journal/")


def test_the_journal_has_its_rule_and_the_reference_docs_hold_no_dated_session_headings():
    assert (ROOT / "docs" / "journal" / "README.md").is_file()
    dated = re.compile(r"^#+ .*\b20\d\d-\d\d-\d\d\b", re.M)
    offenders = [p.name for p in reference_docs() if dated.search(p.read_text())]
    assert not offenders, f"dated section headings belong in docs/journal/: {offenders}"


def test_no_file_points_outside_the_repository():
    hits = outside_pointers(_tracked())
    assert not hits, f"these files point at {OUTSIDE}, which a clone does not have: {hits}"


def test_the_docs_cite_the_repositorys_own_reading_of_the_paper():
    """The paper's reading lives in docs/paper.md; the outside notes it was first taken from are not cited."""
    assert (ROOT / "docs" / "paper.md").is_file()
    citing = [str(p.relative_to(ROOT)) for p in markdown_files() if "reading.md" in p.read_text()]
    assert not citing, f"cite docs/paper.md instead of the outside reading.md: {citing}"


@pytest.mark.parametrize("path", markdown_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_resolves(path):
    assert not broken_links(path), f"{path.relative_to(ROOT)}: links to missing files {broken_links(path)}"


def test_every_generated_block_is_in_a_file_the_renderer_writes():
    tables = _load("_docs_results_tables", ROOT / "tools" / "results_tables.py")
    rendered = {p.resolve() for p in tables.DOCS}
    with_blocks = {p.resolve() for p in markdown_files() if "<!-- results:" in p.read_text()}
    assert with_blocks <= rendered, f"blocks nobody renders: {sorted(str(p) for p in with_blocks - rendered)}"
    assert (ROOT / "README.md").read_text().count("<!-- results:") == 1, "the README shows one generated table"


def test_bench_holds_benchmarks_only():
    runner = _load("_docs_run_benchmarks", ROOT / "bench" / "run_benchmarks.py")
    listed = {name for name, _ in runner.BENCHMARKS}
    assert listed <= {p.name for p in (ROOT / "bench").glob("*.py")}, "run_benchmarks.py names a missing script"
    assert not non_benchmarks(ROOT / "bench", listed), \
        f"not benchmarks (tuning goes to tools/design/, diagnostics to tools/diagnostics/): {non_benchmarks(ROOT / 'bench', listed)}"


def test_the_rule_checks_can_fail(tmp_path):
    """Each checker above flags the thing it is for (so a green run means the rule holds)."""
    (tmp_path / "docs").mkdir()
    page = tmp_path / "docs" / "a.md"
    page.write_text("[ok](a.md) [gone](b.md#x) [web](https://example.org) [here](#top)\n```\n[code](nope.md)\n```\n")
    assert broken_links(page) == ["b.md#x"]
    (tmp_path / "x.py").write_text(f'"""see {OUTSIDE}/paper"""\n')
    assert outside_pointers(["x.py"], tmp_path) == ["x.py"]
    bench = tmp_path / "bench"
    bench.mkdir()
    (bench / "tune.py").write_text('"""Tune the gains."""\n')
    (bench / "bench_x.py").write_text('"""Benchmark: x per second."""\n')
    (bench / "listed.py").write_text('"""Anything."""\n')
    assert non_benchmarks(bench, {"listed.py"}) == ["tune.py"]


# --- make bench: the speed targets, met or missed ----------------------------------------------------------
def _runner():
    return _load("_docs_run_benchmarks", ROOT / "bench" / "run_benchmarks.py")


def test_make_bench_says_met_or_missed_for_every_engine_target_from_the_published_json():
    runner = _runner()
    bench = json.loads((ROOT / "docs" / "data" / "engine_bench.json").read_text())
    verdicts = runner.engine_verdicts(bench)
    assert [v.name for v in verdicts] == [f"{profile} {target}" for profile in bench["profiles"]
                                          for target in runner.ENGINE_TARGETS]
    for v in verdicts:
        assert v.verdict in ("met", "missed")
        assert (v.verdict == "met") == v.holds(v.measured)
    line = runner.format_verdict(verdicts[0])
    assert verdicts[0].verdict in line and f"{verdicts[0].measured:g}"[:3] in line


def test_a_figure_below_its_target_is_missed_and_above_it_met():
    runner = _runner()
    bench = json.loads((ROOT / "docs" / "data" / "engine_bench.json").read_text())
    slow = json.loads(json.dumps(bench))
    for p in slow["profiles"].values():
        for c in ("dcc", "mpid", "hps"):
            p[c]["rtf_cpu"] = 1.0
        p["dcc"]["over_kernel"] = 0.01
    assert {v.verdict for v in runner.engine_verdicts(slow)} == {"missed"}
    fast = json.loads(json.dumps(bench))
    for p in fast["profiles"].values():
        for c in ("dcc", "mpid", "hps"):
            p[c]["rtf_cpu"] = 1e6
        p["dcc"]["over_kernel"] = 1.0
    assert {v.verdict for v in runner.engine_verdicts(fast)} == {"met"}


def test_a_target_whose_figure_is_missing_is_not_reported_as_met():
    runner = _runner()
    verdicts = runner.engine_verdicts({"profiles": {"realistic": {}}})
    assert verdicts and {v.verdict for v in verdicts} == {"not measured"}


def test_a_figure_exactly_at_its_target_meets_it():
    runner = _runner()
    bench = json.loads((ROOT / "docs" / "data" / "engine_bench.json").read_text())
    at = json.loads(json.dumps(bench))
    targets = bench["targets"]
    for p in at["profiles"].values():
        for c in ("dcc", "mpid", "hps"):
            p[c]["rtf_cpu"] = targets["rtf_cpu"][c]
        p["dcc"]["over_kernel"] = targets["dcc_over_kernel"]
    assert {v.verdict for v in runner.engine_verdicts(at)} == {"met"}


def test_the_study_targets_are_judged_in_their_own_direction():
    runner = _runner()
    bench = json.loads((ROOT / "docs" / "data" / "study_bench.json").read_text())
    published = {v.name: v for v in runner.study_verdicts(bench)}
    assert set(published) == {"study throughput, 2 workers over 1", "study overhead per run"}
    assert published["study overhead per run"].at_most and not published["study throughput, 2 workers over 1"].at_most
    changed = json.loads(json.dumps(bench))
    changed["throughput"]["ratio"] = 1.0                   # below 1.8x: missed
    changed["throughput"]["one_worker"]["overhead_fraction"] = 0.2   # above 5 %: missed
    assert {v.verdict for v in runner.study_verdicts(changed)} == {"missed"}
    changed["throughput"]["ratio"] = 2.0
    changed["throughput"]["one_worker"]["overhead_fraction"] = 0.01
    assert {v.verdict for v in runner.study_verdicts(changed)} == {"met"}
    assert runner.study_verdicts({}) == []
