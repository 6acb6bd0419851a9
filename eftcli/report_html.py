"""HTML building blocks of the campaign report: one self-contained page (inline CSS,
images as base64 ``data:`` URIs, no external resources), so a lab can archive one file.
"""

from __future__ import annotations

import base64
import html
import json
import math
from collections.abc import Iterable, Sequence
from typing import Any

CSS = """
body{font-family:DejaVu Sans,Helvetica,Arial,sans-serif;margin:1.5em auto;max-width:62em;color:#111;line-height:1.35}
h1{font-size:1.5em;margin-bottom:.2em} h2{font-size:1.2em;border-bottom:1px solid #999;padding-bottom:.15em;margin-top:1.6em}
h3{font-size:1em;margin:.9em 0 .3em}
table{border-collapse:collapse;margin:.4em 0 .8em;font-size:.86em}
td,th{border:1px solid #bbb;padding:.15em .5em;text-align:left;vertical-align:top}
th{background:#eee} td.num{text-align:right;font-family:DejaVu Sans Mono,monospace}
.meta{color:#444;font-size:.85em} .small{font-size:.8em;color:#555}
.badge{display:inline-block;padding:0 .45em;border-radius:.3em;font-size:.8em;margin-left:.5em;color:#fff}
.ok{background:#2a7a2a} .failed,.error{background:#b00020} .missing,.notrun{background:#777} .stale,.warning{background:#c77700}
#verdict{margin:.6em 0 1em} #verdict h2{margin-top:.3em;border:0}
.verdicts{display:flex;flex-wrap:wrap;gap:.6em}
.card{border:2px solid #777;border-radius:.4em;padding:.35em .7em;min-width:17em;max-width:29em;flex:1}
.card .word{font-size:1.55em;font-weight:bold;letter-spacing:.03em}
.card .cmd{font-weight:bold;margin-left:.4em} .card ul{margin:.2em 0 0 1.1em;padding:0;font-size:.85em}
.card.go{border-color:#2a7a2a} .card.go .word{color:#2a7a2a}
.card.marginal{border-color:#c77700;background:#fff6e6} .card.marginal .word{color:#a35f00}
.card.no-go{border-color:#b00020;background:#fdecef} .card.no-go .word{color:#b00020}
.card.not-checked,.card.re-check{border-color:#777;background:#f2f2f2} .card.not-checked .word,.card.re-check .word{color:#444}
td.pass{color:#2a7a2a;font-weight:bold} td.fail{color:#b00020;font-weight:bold} td.marg{color:#a35f00;font-weight:bold}
td.blank{min-width:12em;border-bottom:1px solid #333} .sign td{height:2.2em}
ul.warnings li{margin:.2em 0} li.error{color:#b00020;font-weight:bold} li.warning{color:#8a4b00} li.info{color:#333}
pre{background:#f6f6f6;border:1px solid #ddd;padding:.5em;font-size:.78em;overflow-x:auto}
img{max-width:100%;border:1px solid #ddd;margin:.3em 0}
div.tw{max-width:100%;overflow-x:auto} table.dense{font-size:.74em} table.dense td,table.dense th{padding:.1em .3em}
details>summary{cursor:pointer;margin:.4em 0}
@media print{div.tw{overflow:visible} details>*{display:block}}
nav a{margin-right:.8em;font-size:.85em}
"""

# Marks every image that decoded (naturalWidth > 0) and is laid out on the page, and every
# section laid out with its heading, so a headless browser's DOM dump shows what rendered.
SCRIPT = """
window.addEventListener('load', function () {
  var imgs = document.querySelectorAll('img'); var ok = 0;
  imgs.forEach(function (im) { var b = im.getBoundingClientRect();
    var r = im.complete && im.naturalWidth > 0 && b.width > 50 && b.height > 50;
    im.setAttribute('data-rendered', r ? 'yes' : 'no'); if (r) { ok += 1; } });
  document.body.setAttribute('data-images', imgs.length + ':' + ok);
  var secs = document.querySelectorAll('section.step'); var shown = 0;
  secs.forEach(function (s) { var h = s.querySelector('h2');
    var r = s.offsetHeight > 0 && h !== null && h.offsetHeight > 0 && h.textContent.length > 0;
    s.setAttribute('data-shown', r ? 'yes' : 'no'); if (r) { shown += 1; } });
  document.body.setAttribute('data-sections', secs.length + ':' + shown);
  var v = document.getElementById('verdict');
  if (v !== null) { var r = v.getBoundingClientRect(); var st = window.getComputedStyle(v);
    var seen = r.height > 0 && r.top >= 0 && r.bottom <= window.innerHeight &&
      st.visibility !== 'hidden' && st.display !== 'none';
    v.setAttribute('data-visible', seen ? 'yes' : 'no');
    v.setAttribute('data-box', [Math.round(r.top), Math.round(r.bottom), window.innerWidth,
      window.innerHeight].join(':')); }
});
"""


def esc(value: Any) -> str:
    """HTML-escape ``str(value)``."""
    return html.escape(str(value), quote=True)


def fmt(value: Any, digits: int = 5) -> str:
    """A value for a table cell: numbers to ``digits`` significant digits, lists as JSON."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return "NaN" if math.isnan(value) else f"{value:.{digits}g}"
    if isinstance(value, list) and value and all(isinstance(x, int | float) for x in value):
        text = "[" + ", ".join(fmt(x, 4) for x in value) + "]"
        return text if len(text) <= 160 else text[:157] + "..."
    if isinstance(value, list | dict):
        text = json.dumps(value, default=str)
        return text if len(text) <= 160 else text[:157] + "..."
    return str(value)


def _cell(value: Any) -> str:
    if isinstance(value, Cell):
        return f'<td class="{value.cls}">{esc(fmt(value.text))}</td>'
    num = isinstance(value, int | float) and not isinstance(value, bool)
    return f'<td class="num">{esc(fmt(value))}</td>' if num else f"<td>{esc(fmt(value))}</td>"


class Cell:
    """A table cell with a class (``pass``, ``fail``, ``marg``, ``blank``) and its text."""

    def __init__(self, text: Any, cls: str) -> None:
        self.text, self.cls = text, cls


#: A blank to fill in by hand in a printed test log.
BLANK = Cell("", "blank")


def verdict_cell(passed: bool | None, text: str | None = None) -> Cell:
    """``ok`` (green) when passed, ``FAIL`` (red) when not, ``MARGINAL`` (amber) for None."""
    if passed is None:
        return Cell(text or "MARGINAL", "marg")
    return Cell(text or ("ok" if passed else "FAIL"), "pass" if passed else "fail")


def table(rows: Iterable[Sequence[Any]], columns: Sequence[str], caption: str = "") -> str:
    """An HTML table of ``rows`` under the header ``columns`` (a :class:`Cell` keeps its class)."""
    head = "".join(f"<th>{esc(c)}</th>" for c in columns)
    body = "".join("<tr>" + "".join(_cell(v) for v in row) + "</tr>" for row in rows)
    cap = f"<caption>{esc(caption)}</caption>" if caption else ""
    cls = ' class="dense"' if len(columns) > 8 else ""
    return (
        f'<div class="tw"><table{cls}>{cap}<thead><tr>{head}</tr></thead>'
        f"<tbody>{body}</tbody></table></div>"
    )


def image(png: bytes, alt: str) -> str:
    """An ``<img>`` with the PNG embedded as a base64 data URI."""
    data = base64.b64encode(png).decode("ascii")
    return f'<figure><img alt="{esc(alt)}" src="data:image/png;base64,{data}"><figcaption class="small">{esc(alt)}</figcaption></figure>'


def badge(status: str) -> str:
    """A coloured status label: ok (green), failed or error (red), warning or stale (amber),
    not run or missing (grey).  Green is only ever ``"ok"``."""
    cls = {
        "ok": "ok",
        "failed": "failed",
        "error": "error",
        "warning": "warning",
        "missing": "missing",
        "not run": "notrun",
        "stale": "stale",
    }.get(status, "notrun")
    return f'<span class="badge {cls}">{esc(status)}</span>'


def pre(text: str) -> str:
    """Preformatted text (e.g. a command's printed summary)."""
    return f"<pre>{esc(text)}</pre>"


def folded(summary: str, inner_html: str) -> str:
    """A collapsed block (``<details>``) with a one-line summary; opened when printed."""
    return f"<details><summary>{esc(summary)}</summary>{inner_html}</details>"


def page(title: str, meta: str, first: str, nav: Sequence[tuple[str, str]], body: str) -> str:
    """The whole HTML document: title, one line of metadata, ``first`` (the verdict, on the
    first screen), the navigation, then ``body``."""
    links = "".join(f'<a href="#{esc(i)}">{esc(t)}</a>' for i, t in nav)
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>{esc(title)}</title><style>{CSS}</style><script>{SCRIPT}</script></head>"
        f'<body><h1>{esc(title)}</h1><p class="meta">{meta}</p>{first}<nav>{links}</nav>'
        f"{body}</body></html>\n"
    )
