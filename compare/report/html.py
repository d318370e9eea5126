"""HTML of the report: one self-contained page (images inline as data URIs, no network).

Everything that comes from a scene file or a summary (names, descriptions, settings, reasons)
goes through :func:`esc`, so a ``<script>`` in a description shows as text. Pure functions:
strings in, strings out; the caller writes the file.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Iterable, Sequence
from typing import Any

CSS = """
:root { --fg:#1d2330; --muted:#5b6475; --line:#d9dde5; --bg:#f7f8fa; --card:#fff; --accent:#3056d3; }
* { box-sizing: border-box; }
body { margin:0; font:14px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, sans-serif;
       color:var(--fg); background:var(--bg); }
.layout { display:flex; align-items:flex-start; }
nav.toc { position:sticky; top:0; height:100vh; overflow-y:auto; width:210px; flex:none;
          padding:16px 12px; background:#eef0f4; border-right:1px solid var(--line); }
nav.toc h2 { font-size:13px; text-transform:uppercase; letter-spacing:.05em; color:var(--muted); margin:0 0 8px; }
nav.toc a { display:block; padding:3px 6px; color:var(--fg); text-decoration:none; border-radius:4px;
            overflow:hidden; text-overflow:ellipsis; white-space:nowrap; }
nav.toc a:hover { background:#dde2ec; }
main { flex:1; min-width:0; padding:20px 28px 60px; max-width:1400px; }
h1 { font-size:22px; margin:0 0 4px; }
h2 { font-size:19px; margin:36px 0 6px; padding-top:8px; border-top:2px solid var(--line); }
h3 { font-size:15px; margin:22px 0 6px; }
p.meta, p.desc { color:var(--muted); margin:2px 0 10px; }
table { border-collapse:collapse; margin:6px 0 12px; background:var(--card); font-size:12.5px; }
th, td { border:1px solid var(--line); padding:3px 7px; text-align:right; white-space:nowrap; }
th { background:#eef0f4; font-weight:600; }
td.l, th.l { text-align:left; }
td .wrap { white-space:normal; display:inline-block; min-width:160px; max-width:210px; }
table.summary { font-size:12px; }
table.summary th, table.summary td { padding:3px 5px; }
caption { caption-side:top; text-align:left; color:var(--muted); padding:2px 0 4px; font-size:12px; }
.scroll { overflow-x:auto; max-width:100%; }
.grid { display:flex; flex-wrap:wrap; gap:12px; }
figure.card { margin:0; background:var(--card); border:1px solid var(--line); border-radius:6px;
              padding:8px; width:272px; }
figure.card img.px { width:256px; height:auto; image-rendering:pixelated; display:block; margin-bottom:4px; }
figure.card figcaption { font-size:12px; color:var(--muted); word-break:break-all; }
figure.card figcaption b { color:var(--fg); }
.plots { display:flex; flex-wrap:wrap; gap:12px; }
.bars { display:flex; flex-wrap:wrap; gap:8px 24px; margin:4px 0 10px; }
.plots img { width:560px; max-width:100%; height:auto; background:#fff; border:1px solid var(--line); border-radius:6px; }
img.bar { width:440px; max-width:100%; height:auto; display:block; }
.rowlabel { font-size:11px; color:var(--muted); margin:2px 0; }
.badge { display:inline-block; padding:1px 7px; margin:2px 3px 2px 0; border-radius:10px; font-size:12px;
         background:#e4e8f0; color:var(--fg); }
.badge.on { background:#dbe8ff; color:#1b3f99; }
details { margin:6px 0; }
summary { cursor:pointer; color:var(--accent); }
ul.left { margin:4px 0 8px; padding-left:20px; color:var(--muted); }
.good { color:#1a7f37; } .bad { color:#b42318; }
"""


def esc(x: Any) -> str:
    """``html.escape(str(x), quote=True)``: the only way scene text enters the page."""
    return html.escape("" if x is None else str(x), quote=True)


def fmt(x: Any, digits: int = 3) -> str:
    """Numbers for tables: ``digits`` significant figures; None/missing as an en dash."""
    if x is None:
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return str(x)
    if isinstance(x, float):
        if x == 0.0:
            return "0"
        return f"{x:.{digits}g}" if abs(x) < 10 ** digits else f"{x:.0f}"
    return str(x)


def fmt_s(seconds: Any) -> str:
    """A duration with a unit that keeps 3 significant figures readable."""
    if seconds is None:
        return "–"
    s = float(seconds)
    if s < 1e-3:
        return f"{s * 1e6:.3g} µs"
    if s < 1.0:
        return f"{s * 1e3:.3g} ms"
    return f"{s:.3g} s"


def data_uri(png: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def img(png: bytes, alt: str, cls: str = "", width: int | None = None, height: int | None = None) -> str:
    """An inline ``<img>`` with escaped alt text (and intrinsic size, so the layout is stable)."""
    size = f' width="{int(width)}" height="{int(height)}"' if width and height else ""
    c = f' class="{esc(cls)}"' if cls else ""
    return f'<img{c} src="{data_uri(png)}" alt="{esc(alt)}"{size}>'


def table(headers: Sequence[str], rows: Iterable[Sequence[Any]], *, caption: str = "",
          left: int = 1, cls: str = "") -> str:
    """A table; the first ``left`` columns are left-aligned text, the rest formatted numbers.

    Cells that are already HTML must be wrapped in :class:`Raw`; everything else is escaped.
    """
    def cell(i, v, tag="td"):
        cls = ' class="l"' if i < left else ""
        body = v.html if isinstance(v, Raw) else esc(fmt(v))
        return f"<{tag}{cls}>{body}</{tag}>"
    cap = f"<caption>{esc(caption)}</caption>" if caption else ""
    head = "".join(cell(i, h, "th") for i, h in enumerate(headers))
    body = "".join("<tr>" + "".join(cell(i, v) for i, v in enumerate(r)) + "</tr>" for r in rows)
    tcls = f' class="{esc(cls)}"' if cls else ""
    return f'<div class="scroll"><table{tcls}>{cap}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table></div>'


class Raw:
    """A table cell that is already safe HTML (built by this module from escaped parts)."""

    def __init__(self, html_text: str):
        self.html = html_text


def anchor(name: str) -> str:
    return "scene-" + "".join(c if c.isalnum() or c in "-_" else "_" for c in name)


def page(title: str, meta_line: str, toc: Sequence[tuple[str, str]], body: str) -> str:
    """The whole document: sticky table of contents (``(anchor, label)``) and the body HTML."""
    links = "".join(f'<a href="#{esc(a)}">{esc(label)}</a>' for a, label in toc)
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>{esc(title)}</title><style>{CSS}</style></head><body>"
            f'<div class="layout"><nav class="toc" aria-label="Contents"><h2>Contents</h2>{links}</nav>'
            f"<main><h1>{esc(title)}</h1><p class=\"meta\">{meta_line}</p>{body}</main></div>"
            "</body></html>\n")
