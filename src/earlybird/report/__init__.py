"""Self-contained interactive HTML reports."""

from earlybird.report.html import plan_report_html, write_plan_report

__all__ = ["plan_report_html", "write_plan_report"]
