"""``wfdmpc report DIR [--out REPORT_DIR] [--paper-table RESULTS_DIR] [--no-flow]``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "report", help="figures, report.md and a self-contained report.html from a sweep, "
        "compare or run directory")
    p.add_argument("dir", type=Path, metavar="DIR",
                   help="sweep (sweep.json), compare (compare.json) or run (summary.json) dir")
    p.add_argument("--out", type=Path, metavar="REPORT_DIR", help="default: DIR/report")
    p.add_argument("--paper-table", type=Path, metavar="RESULTS_DIR",
                   help="also write RESULTS_DIR/paper-sweep.json and paper-comparison.md "
                   "(sweep directories only)")
    p.add_argument("--no-flow", action="store_true",
                   help="skip the flow-field figure (it rebuilds the spun-up farm)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # Imported here for start-up time: wfdmpc.report pulls in matplotlib and xarray (0.6 s of
    # the 0.9 s import, measured with -X importtime), which every role process started as
    # 'python -m wfdmpc agent …' would otherwise pay.
    from wfdmpc.report import ReportError, build_report
    from wfdmpc.report.data import directory_kind

    try:
        if args.paper_table is not None and directory_kind(args.dir) != "sweep":
            raise ReportError(f"--paper-table needs a sweep directory; {args.dir} has no "
                              "sweep.json")
        result = build_report(args.dir, args.out, flow=not args.no_flow)
    except ReportError as err:
        print(f"wfdmpc report: {err}", file=sys.stderr)
        return 2
    print(f"report: {result.markdown}, {result.html} ({len(result.figures)} figures)")
    for note in result.notes:
        print(f"note: {note}", file=sys.stderr)
    if args.paper_table is not None:
        from wfdmpc.report.paper_table import write_paper_table  # start-up time, as above

        for path in write_paper_table(args.dir, args.paper_table):
            print(f"results: {path}")
    return 0
