"""The HTML report, rebuilt from ``summary.json`` and the EXR files alone.

-   :mod:`compare.report.page`: :func:`build_page` / :func:`write_report`, the context of the
    report's templates (what is on the page).
-   :mod:`compare.report.html`: the Jinja2 page shell (templates, autoescaping, one style sheet).
-   :mod:`compare.report.figures`: the figures, as PNG bytes.
-   :mod:`compare.report.summary_section`: the ranked summary and its paragraph of findings.
-   :mod:`compare.report.viewer`: the image viewer (:func:`viewer_context` for any list of named
    linear-sRGB images; the ``viewer`` macro of ``templates/viewer.html.j2``; ``viewer.js``).

``compare report --rebuild --out DIR`` rebuilds an existing report directory's page.
"""

from __future__ import annotations

from compare.report.page import build_page, featured_variants, write_report
from compare.report.viewer import ViewerImage, viewer_context, viewer_page

__all__ = ["ViewerImage", "build_page", "featured_variants", "viewer_context", "viewer_page", "write_report"]
