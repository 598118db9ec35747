"""The README and docs/ read as reference for a newcomer: no development-history wording, the
papers cited by name (never by the number of their file in the project's corpus), no pointer outside the
repository, the README within 15 KB, and every relative Markdown link resolving to a file.

Each check is a function of the text, so a planted bug (a broken link, a diary sentence) is
caught by the same code that checks the shipped files (``test_checks_catch_planted_bugs``).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
README_MAX_BYTES = 15 * 1024


def documents() -> list[Path]:
    """The README and every Markdown file under docs/ (and the per-directory READMEs)."""
    found = [README, *sorted((ROOT / "docs").rglob("*.md"))]
    found += [p for p in (ROOT / "experiments" / "README.md", ROOT / "fmus" / "README.md") if p.is_file()]
    return found


#: wording of a development diary: what changed when, sessions, before/after tables
HISTORY = [
    r"\b(this|previous|last|earlier|that|next) session\b",
    r"\bno longer\b",
    r"\bused to\b",
    r"\bnow\b",
    r"\bas before\b",
    r"\bbefore\s*(→|->)\s*after\b",
    r"\bbefore and after\b",
    r"\bhow it got there\b",
    r"\bat the start of this work\b",
    r"\bnew:",
    r"^\|\s*\**(before|after|now|previously|old|new)\b",
    r"\b(was|were) (changed|replaced|removed|added|cut|rewritten|sped up|raised|lowered|moved)\b",
]
#: a paper named by its corpus number instead of its authors
SEED_PAPER = r"seed (paper )?0*0[024]|seed[- ]paper"
#: a pointer into the project's issue tracker, which a reader of the product does not see
TRACKER = r"\b(issue|task) #?\d+\b"
#: pointers outside the repository (it stands alone)
#: (written apart, so that a repository grep for such pointers does not find this file)
OUTSIDE = [r"\.\./" + r"shared\b", r"\bshared" + r"/seeds\b", r"\bMODELS\." + r"md\b", r"\bARCHITECTURE\." + r"md\b"]

_LINK = re.compile(r"(?<!!)\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)|!\[[^\]]*\]\(([^)\s]+)\)")


def history_wording(text: str) -> list[str]:
    """The lines of ``text`` with development-history wording, as 'line N: …'."""
    hits = []
    for number, line in enumerate(text.splitlines(), 1):
        if any(re.search(p, line, re.IGNORECASE) for p in HISTORY):
            hits.append(f"line {number}: {line.strip()}")
    return hits


def seed_wording(text: str) -> list[str]:
    return [f"line {n}: {line.strip()}" for n, line in enumerate(text.splitlines(), 1)
            if re.search(SEED_PAPER, line, re.IGNORECASE)]


def outside_pointers(text: str) -> list[str]:
    return [f"line {n}: {line.strip()}" for n, line in enumerate(text.splitlines(), 1)
            if any(re.search(p, line) for p in OUTSIDE) or re.search(TRACKER, line, re.IGNORECASE)]


def product_sources() -> list[Path]:
    """The text a user meets besides the docs: the package's and the plant models' sources (their
    docstrings are ``--help`` and ``list`` text), the shipped experiments, sweeps and robot files."""
    found = []
    for folder, patterns in (("cdrm_cosim", ("*.py",)), ("plant_models", ("*.py", "*.c", "*.h", "*.toml")),
                             ("experiments", ("*.toml",)), ("sweeps", ("*.toml",))):
        for pattern in patterns:
            found += sorted((ROOT / folder).rglob(pattern))
    return found


def relative_links(text: str) -> list[str]:
    """The relative link targets of ``text`` (no URL, no pure #anchor), without their #anchor,
    outside fenced code blocks."""
    text = re.sub(r"^```.*?^```", "", text, flags=re.MULTILINE | re.DOTALL)
    targets = []
    for match in _LINK.finditer(text):
        target = match.group(1) or match.group(2)
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.IGNORECASE) or target.startswith("#"):
            continue
        targets.append(target.split("#", 1)[0])
    return targets


def broken_links(path: Path, text: str) -> list[str]:
    return [t for t in relative_links(text) if not (path.parent / t).exists()]


@pytest.mark.parametrize("path", documents(), ids=lambda p: str(p.relative_to(ROOT)))
def test_document_reads_as_reference(path: Path):
    text = path.read_text(encoding="utf-8")
    assert history_wording(text) == [], "development-history wording"
    assert seed_wording(text) == [], "a paper named by its corpus number; cite its authors (docs/references.md)"
    assert outside_pointers(text) == [], "a pointer outside the repository"
    assert broken_links(path, text) == [], "relative links that do not resolve"


def test_product_text_points_nowhere_outside():
    hits = {str(p.relative_to(ROOT)): outside_pointers(p.read_text(encoding="utf-8")) for p in product_sources()}
    assert {path: lines for path, lines in hits.items() if lines} == {}, "a pointer outside the repository"


def test_readme_size():
    assert README.stat().st_size <= README_MAX_BYTES, f"README.md is {README.stat().st_size} bytes"


def test_readme_keeps_the_quick_start_and_ci_commands():
    text = README.read_text(encoding="utf-8")
    assert "pip install -e '.[test]' && python -m pytest -q" in text  # .ci/run runs it verbatim
    assert ("pip install -e . && cdrm-cosim run experiments/cdrm8_adaptive_vs_pid.toml "
            "experiments/cdrm8_payload.toml --out runs --report runs/report.md") in text
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert "pip install -e '.[test]' && python -m pytest -q" in ci


def test_cli_page_documents_every_command():
    """docs/cli.md has a section per command and a row per bench target (names read from the
    command modules' source and the benchmark registry, as ``--help`` lists them)."""
    from cdrm_cosim.benchmarks import targets
    from cdrm_cosim.commands import summaries

    text = (ROOT / "docs" / "cli.md").read_text(encoding="utf-8")
    headings = set(re.findall(r"^## (\S+)\s*$", text, re.MULTILINE))
    assert [name for name, _, _ in summaries() if name not in headings] == [], "commands without a section"
    assert [t for t in targets() if f"| `{t}` |" not in text] == [], "bench targets without a row"


def test_references_name_the_three_papers():
    text = (ROOT / "docs" / "references.md").read_text(encoding="utf-8")
    for needle in ("Z. Wang, H. Zhang, T. Tang, Q. Li",
                   "Adaptive Control of KNTU Planar Cable-Driven Parallel Robot with Uncertainties in Dynamic and "
                   "Kinematic Parameters",
                   "A. Alikhani, M. Vali", "Sliding Mode Control of a Cable-driven Robot via Double-Integrator Sliding "
                   "Surface", "ICCRC 2012", "IPCSIT vol. 43"):
        assert needle in text


def test_checks_catch_planted_bugs(tmp_path: Path):
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "there.md").write_text("x")
    page = tmp_path / "README.md"
    good = "See [there](docs/there.md#part), [web](https://example.org), [anchor](#top).\n"
    assert broken_links(page, good) == []
    assert broken_links(page, good + "And [gone](docs/gone.md).\n") == ["docs/gone.md"]
    assert broken_links(page, "```\n[in code](nowhere.md)\n```\n") == []
    assert history_wording("The loop runs at 29× real time.") == []
    for diary in ("The loop now runs at 29×.", "| before (start of this work) | 12.8 |",
                  "Measured in this session.", "the plant FMU 38 → 18 ms (before → after)",
                  "The registry no longer imports scipy."):
        assert history_wording(diary), diary
    seed = "seed"  # written apart, so that a grep of the repository for the wording finds no hit here
    assert seed_wording(f"the paper's experiments ({seed} 000)") and seed_wording(f"{seed} paper 004")
    assert seed_wording(f"{seed}-paper 002")
    assert seed_wording("32 members, random seed 2026") == []
    shared, models = "../" + "shared", "MODELS." + "md"
    assert outside_pointers(f"see {shared}/seeds/000.txt") and outside_pointers(f"{models} restates it")
    assert outside_pointers("see docs/architecture.md") == []
    assert outside_pointers("the generic family (issue 20)") and outside_pointers("see task #7")
    assert outside_pointers("a 2-s issue of tensions") == []
