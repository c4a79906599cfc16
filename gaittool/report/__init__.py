"""The PDF report: templates (``template.py``), what the report shows (``content.py``), plots
(``plots.py``) and page layout (``pdf.py``). Layouts live in the top-level ``templates/`` folder.

``write_report`` and ``ReportSession`` are imported lazily: loading a template does not import matplotlib or reportlab.
"""
from __future__ import annotations

from gaittool.report.template import Template, load_template

__all__ = ["write_report", "ReportSession", "load_template", "Template"]


def __getattr__(name):
    if name in ("write_report", "ReportSession"):
        from gaittool.report import pdf

        return getattr(pdf, name)
    raise AttributeError(f"module 'gaittool.report' has no attribute {name!r}")
