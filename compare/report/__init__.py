"""The HTML report, rebuilt from ``summary.json`` and the EXR files alone.

-   :mod:`compare.report.page`: :func:`build_page` / :func:`write_report`, the context of the
    report's templates (what is on the page).
-   :mod:`compare.report.html`: the Jinja2 page shell (templates, autoescaping, one style sheet).
-   :mod:`compare.report.figures`: the figures, as PNG bytes.

``compare report --rebuild --out DIR`` rebuilds an existing report directory's page.
"""

from __future__ import annotations

from compare.report.page import build_page, featured_variants, write_report

__all__ = ["build_page", "featured_variants", "write_report"]
