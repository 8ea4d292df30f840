"""``ilc report``: rebuild the HTML and PDF report of a case directory from its artifacts alone."""

from __future__ import annotations

from pathlib import Path

__all__ = ["register", "run"]


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "report", help="rebuild the HTML and PDF report of a case directory from its artifacts",
        description="Read the artifacts under CASE_DIR (as written by `ilc run`) and write report.html and "
        "report.pdf; nothing is recomputed. --study adds the section of an `ilc study` (its maps and table).")
    parser.add_argument("case", type=Path, metavar="CASE_DIR", help="e.g. out/thesis")
    parser.add_argument("--html", type=Path, help="HTML file (default CASE_DIR/report.html)")
    parser.add_argument("--pdf", type=Path, help="PDF file (default CASE_DIR/report.pdf)")
    parser.add_argument("--study", type=Path, action="append", default=[], metavar="DIR",
                        help="add the section of the study in DIR (where `ilc study` wrote study.json); repeatable")
    parser.set_defaults(handler=run)


def run(args) -> int:
    from reports.build import build_report

    files = build_report(args.case, args.html, args.pdf, studies=args.study)
    print(f"report: {files.html}")
    print(f"        {files.pdf} ({files.layout.pages} pages)")
    return 0
