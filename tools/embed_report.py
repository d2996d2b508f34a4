"""Copy a generated full-size report into the docs: ``docs/report/`` and the summary in ``docs/reproduction.md``.

Usage (after ``swarmforage reproduce --profiles paper,original --store study.sqlite --stored-only --out OUT``)::

    .venv/bin/python tools/embed_report.py OUT

``docs/report/report.md`` and the figures it shows become the report as generated (the folder is
replaced); ``docs/reproduction.md`` gets the report's two sections "What reproduces and what does
not" and "The study's claims" (headings one level down) between the markers
``<!-- full-size report: begin -->`` and ``<!-- full-size report: end -->``, the rest of the page
untouched. The README's verdict table is written by hand from the same summary;
``tests/test_docs_reproduction.py`` checks that the three agree.
"""

from __future__ import annotations

import argparse
import re
import shutil
import sys
from pathlib import Path

BEGIN, END = "<!-- full-size report: begin -->", "<!-- full-size report: end -->"
SECTIONS = (("## What reproduces and what does not", "## How long it took"), ("## The study's claims", "## Experiments"))
FIGURE = re.compile(r"\]\((figures/[^)]+\.png)\)")


def excerpt(report: str) -> str:
    """The report's summary and claims sections, each heading one level down (they sit under a page's ``##``)."""
    parts = []
    for head, stop in SECTIONS:
        if head not in report:
            raise SystemExit(f"embed_report: the report has no section {head!r}")
        parts.append(head + report.split(head, 1)[1].split(stop, 1)[0])
    return re.sub(r"^(#+) ", lambda m: "#" + m.group(1) + " ", "".join(parts), flags=re.M).strip()


def embed(doc: str, part: str) -> str:
    """``doc`` with the text between its markers replaced by ``part``."""
    if doc.count(BEGIN) != 1 or doc.count(END) != 1:
        raise SystemExit(f"embed_report: the page must hold {BEGIN} and {END} once each")
    head, rest = doc.split(BEGIN, 1)
    return head + BEGIN + "\n\n" + part + "\n\n" + END + rest.split(END, 1)[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path, help="the reproduce --out folder (report.md, figures/)")
    ap.add_argument("--docs", type=Path, default=Path(__file__).resolve().parents[1] / "docs",
                    help="the docs folder to update (default: this checkout's)")
    args = ap.parse_args(argv)
    source = args.out / "report.md"
    if not source.is_file():
        raise SystemExit(f"embed_report: {source} does not exist (run swarmforage reproduce --out {args.out} first)")
    report = source.read_text()
    if "- mode: **full**" not in report:
        raise SystemExit(f"embed_report: {source} is not a full-size report (mode must be full, not quick)")
    page = args.docs / "reproduction.md"
    updated = embed(page.read_text(), excerpt(report))
    target = args.docs / "report"
    if target.resolve() != args.out.resolve():
        if target.exists():
            shutil.rmtree(target)
        (target / "figures").mkdir(parents=True)
        (target / "report.md").write_text(report)
        for figure in FIGURE.findall(report):
            shutil.copy(args.out / figure, target / figure)
    page.write_text(updated)
    print(f"embed_report: {page} and {target}/ updated from {source}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
