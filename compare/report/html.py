"""The page shell of every HTML page the package writes: Jinja2 templates with autoescaping.

The report (:mod:`compare.report.page`), the stability page (:mod:`compare.report.stability_page`)
and the check page (:mod:`compare.experiment.regression`) are templates under ``compare/report/templates/`` that
extend ``base.html.j2`` (one table of contents, one style sheet, ``compare/report/style.css``,
inlined so a page is self-contained: images are data URIs, nothing is fetched).

Autoescaping is on for every template: anything that comes from a scene file or a record
(names, descriptions, settings, reasons) is text, so a ``<script>`` in a description shows as
text. HTML built in Python must be :class:`markupsafe.Markup`, whose ``format`` escapes its
arguments.
"""

from __future__ import annotations

import base64
from functools import lru_cache
from pathlib import Path
from typing import Any

from markupsafe import Markup, escape

from compare.core.textfmt import fmt, fmt_s

__all__ = ["Markup", "anchor", "data_uri", "environment", "esc", "fmt", "fmt_s", "image", "render"]

TEMPLATES = Path(__file__).resolve().parent / "templates"
CSS_PATH = Path(__file__).resolve().parent / "style.css"


def esc(x: Any) -> Markup:
    """The escaped text of ``x`` (None as empty): what autoescaping does to a template value."""
    return escape("" if x is None else str(x))


def data_uri(png: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def image(png: bytes, alt: str, cls: str = "", width: int | None = None,
          height: int | None = None) -> dict[str, Any]:
    """An inline image for the ``img`` macro: data URI, alt text, class and intrinsic size (so
    the layout does not move while the page loads)."""
    return {"src": data_uri(png), "alt": alt, "cls": cls, "width": width, "height": height}


def anchor(name: str) -> str:
    """The in-page id of a scene: ``scene-`` and the name with anything but ``[A-Za-z0-9_-]`` as ``_``."""
    return "scene-" + "".join(c if c.isalnum() or c in "-_" else "_" for c in name)


@lru_cache(maxsize=1)
def environment():
    """The Jinja2 environment of the package's templates (autoescaping on; an undefined name is an error)."""
    import jinja2

    env = jinja2.Environment(loader=jinja2.FileSystemLoader(TEMPLATES), autoescape=True,
                             undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True,
                             keep_trailing_newline=True)
    env.filters.update(fmt=fmt, fmt_s=fmt_s, anchor=anchor)
    env.tests["markup"] = lambda v: isinstance(v, Markup)
    return env


def render(template: str, **context: Any) -> str:
    """Render ``templates/<template>`` with ``context`` (and the style sheet as ``css``)."""
    return environment().get_template(template).render(css=Markup(CSS_PATH.read_text()), **context)
