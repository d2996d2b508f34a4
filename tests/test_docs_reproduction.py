"""The README's verdict counts are the full-size report's (issue 25: they were the quick report's).

docs/reproduction.md holds the summary and the claims of the generated full-size report
(``docs/report/report.md``) between two markers; the README's table of verdict counts must
equal that summary, profile by profile, and name the experiments the report leaves out.
"""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "reproduction.md"
REPORT = ROOT / "docs" / "report" / "report.md"
README = ROOT / "README.md"


def _embed_tool():
    """tools/embed_report.py, the script that writes the docs' copy of a report (not a package module)."""
    spec = importlib.util.spec_from_file_location("embed_report", ROOT / "tools" / "embed_report.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


TOOL = _embed_tool()
BEGIN, END = TOOL.BEGIN, TOOL.END
_SUMMARY = re.compile(r"^- \*\*(\w+)\*\* profile, (\d+) claims: (\d+) agree, (\d+) differ, (\d+) undecided .*?, "
                      r"(\d+) not measured, (\d+) not testable here", re.M)
_ROW = re.compile(r"^\| (paper|original) \| (\d+) \| (\d+) \| (\d+) \| (\d+) \| (\d+) \| (\d+) \|$", re.M)
#: the summary's lines under a profile that name experiments whose claims the counts leave out: not run into
#: the report, or (``reproduce --stored-only``) incomplete in the ledger
_LEFT_OUT = re.compile(r"^  - (?:not in this report|incomplete in the ledger) under (\w+)[^:]*: (.*?)(?: —|$)", re.M)


def summary_counts(markdown: str) -> dict[str, tuple[int, ...]]:
    """profile -> (claims, agree, differ, undecided, not measured, not testable) of a report's summary."""
    return {m.group(1): tuple(int(g) for g in m.groups()[1:]) for m in _SUMMARY.finditer(markdown)}


def embedded_report(doc: str) -> str:
    assert doc.count(BEGIN) == 1 and doc.count(END) == 1, "docs/reproduction.md must hold the report once"
    return doc.split(BEGIN, 1)[1].split(END, 1)[0]


def readme_counts(readme: str) -> dict[str, tuple[int, ...]]:
    section = readme.split("**What the full-size report says**", 1)[1].split("\n\n|", 1)[1].split("\n\n", 1)[0]
    return {m.group(1): tuple(int(g) for g in m.groups()[1:]) for m in _ROW.finditer("|" + section)}


def test_the_summary_parser_reads_the_report_format():
    line = ("- **paper** profile, 38 claims: 19 agree, 12 differ, 4 undecided (the 95 % CI cannot tell), "
            "0 not measured, 3 not testable here; differ: a, b")
    assert summary_counts(line) == {"paper": (38, 19, 12, 4, 0, 3)}
    assert summary_counts(line.replace("38 claims", "38 claim")) == {}


def test_the_left_out_parser_reads_both_kinds_of_line():
    text = ("  - incomplete in the ledger under paper, so not in these counts: gains (10 claims; 1 of 9 runs stored)\n"
            "  - not in this report under original: vision-foraging (7 claims), gains (10 claims) — run them")
    found = _LEFT_OUT.findall(text)
    assert found == [("paper", "gains (10 claims; 1 of 9 runs stored)"),
                     ("original", "vision-foraging (7 claims), gains (10 claims)")]
    assert [re.findall(r"([\w-]+) \(\d+ claims[);]", left) for _, left in found] == [["gains"],
                                                                                   ["vision-foraging", "gains"]]


def test_docs_hold_the_generated_full_size_report_and_its_summary():
    report, doc = REPORT.read_text(), DOC.read_text()
    assert "- mode: **full**" in report, "docs/report/report.md must be a full-size report"
    embedded = embedded_report(doc)
    counts = summary_counts(report)
    assert set(counts) == {"paper", "original"}
    assert summary_counts(embedded) == counts
    assert _LEFT_OUT.findall(embedded) == _LEFT_OUT.findall(report)
    for profile, (claims, *verdicts) in counts.items():
        assert sum(verdicts) == claims, profile


def test_the_readme_verdict_counts_are_the_full_size_reports():
    report, readme = REPORT.read_text(), README.read_text()
    counts = summary_counts(report)
    assert readme_counts(readme) == counts
    assert "quick report says" not in readme
    section = readme.split("**What the full-size report says**", 1)[1].split("\n\n|", 1)[0]
    for profile, left in _LEFT_OUT.findall(report):
        for name in re.findall(r"([\w-]+) \(\d+ claims[);]", left):
            assert name in section, f"the README must say the report leaves out {name} ({profile})"


def test_the_embedded_copy_is_what_the_tool_makes_from_the_report():
    """docs/reproduction.md between its markers is exactly tools/embed_report.py's excerpt of docs/report/report.md
    (a hand edit of the copy, or a report regenerated without re-embedding, fails here)."""
    doc = DOC.read_text()
    assert TOOL.embed(doc, TOOL.excerpt(REPORT.read_text())) == doc
    assert TOOL.embed(doc, "changed") != doc


def test_the_tool_refuses_a_quick_report_and_a_page_without_markers(tmp_path):
    (tmp_path / "report.md").write_text(REPORT.read_text().replace("- mode: **full**", "- mode: **quick**"))
    with pytest.raises(SystemExit, match="not a full-size report"):
        TOOL.main([str(tmp_path), "--docs", str(tmp_path)])
    with pytest.raises(SystemExit, match="markers|must hold"):
        TOOL.embed("no markers here", "x")
