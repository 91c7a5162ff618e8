"""Reports: figures (matplotlib, Agg), Markdown and self-contained HTML from run directories;
the paper-comparison tables; the generated scenario reference."""

from wfdmpc.report.build import ReportResult, build_report
from wfdmpc.report.data import ReportError

__all__ = ["ReportError", "ReportResult", "build_report"]
