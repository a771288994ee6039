"""One self-contained HTML report for a study: sections of text, figures, tables and verdicts.

The studies (``python -m cosim study turkseven``, ``... study herzig``) describe their report as plain data —
:class:`Section` objects holding paragraphs, PNG paths, pandas DataFrames and :class:`Verdict` objects — and
:func:`write_report` turns it into ``report.html`` beside its figures. The page carries a small script that counts,
after loading, the figures that rendered and the table cells that are filled, and writes the counts into the
``<body>`` element's ``data-*`` attributes, so that a headless browser's dumped DOM tells a test whether the page a
person would open is complete (:func:`read_render_check`).
"""

from __future__ import annotations

import html
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import pandas as pd


@dataclass(frozen=True)
class Verdict:
    """A claim of a paper and what the study found.

    ``holds`` is True (the claim holds), False (it does not) or None (the study cannot decide, e.g. a case failed);
    ``evidence`` states the numbers the verdict rests on.
    """

    claim: str
    holds: bool | None
    evidence: str

    @property
    def label(self) -> str:
        return {True: "holds", False: "does not hold", None: "undecided"}[self.holds]


@dataclass
class Section:
    """A titled part of the report; everything in it is optional and rendered in the order listed here."""

    title: str
    paragraphs: Sequence[str] = ()
    verdicts: Sequence[Verdict] = ()
    tables: Sequence[tuple[str, pd.DataFrame]] = ()  # (caption, table)
    figures: Sequence[tuple[str, str | os.PathLike]] = ()  # (caption, PNG path relative to the report or absolute)
    float_format: str = "{:.4g}"


@dataclass
class Report:
    title: str
    sections: list[Section] = field(default_factory=list)
    subtitle: str = ""


_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 72rem; margin: 2rem auto; padding: 0 1rem; color: #222; }
h1 { margin-bottom: 0.2rem; } .subtitle { color: #555; margin-top: 0; }
table { border-collapse: collapse; margin: 0.5rem 0 1.5rem; font-size: 0.9rem; }
th, td { border: 1px solid #ccc; padding: 0.25rem 0.5rem; text-align: right; }
th { background: #f2f2f2; } caption { caption-side: top; text-align: left; font-weight: 600; padding: 0.3rem 0; }
figure { margin: 1rem 0 2rem; } figure img { max-width: 100%; } figcaption { color: #444; font-size: 0.9rem; }
.verdict { border-left: 0.4rem solid #999; padding: 0.4rem 0.8rem; margin: 0.6rem 0; background: #fafafa; }
.verdict.holds { border-color: #2a8a2a; } .verdict.fails { border-color: #c0392b; }
.verdict.undecided { border-color: #d68910; } .verdict .label { font-weight: 700; text-transform: uppercase; }
"""

# Runs after every image has loaded or failed: counts what a reader would see.
_CHECK_SCRIPT = """
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var shown = imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; }).length;
  var cells = Array.prototype.slice.call(document.querySelectorAll('td'));
  var empty = cells.filter(function (c) { return c.textContent.trim() === ''; }).length;
  var b = document.body;
  b.setAttribute('data-figures', String(imgs.length));
  b.setAttribute('data-figures-shown', String(shown));
  b.setAttribute('data-tables', String(document.querySelectorAll('table').length));
  b.setAttribute('data-cells', String(cells.length));
  b.setAttribute('data-cells-empty', String(empty));
  b.setAttribute('data-checked', 'yes');
});
"""


def _table_html(caption: str, table: pd.DataFrame, float_format: str) -> str:
    def cell(v) -> str:
        if isinstance(v, float):
            return "n/a" if v != v else float_format.format(v)
        return html.escape(str(v))

    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in table.columns)
    rows = "".join("<tr>" + "".join(f"<td>{cell(v)}</td>" for v in row) + "</tr>"
                   for row in table.itertuples(index=False, name=None))
    return f"<table><caption>{html.escape(caption)}</caption><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>"


def _verdict_html(v: Verdict) -> str:
    css = {True: "holds", False: "fails", None: "undecided"}[v.holds]
    return (f'<div class="verdict {css}"><span class="label">{v.label}</span> — {html.escape(v.claim)}'
            f"<br>{html.escape(v.evidence)}</div>")


def _figure_src(figure: str | os.PathLike, directory: Path) -> str:
    path = Path(figure)
    if path.is_absolute():
        path = Path(os.path.relpath(path, directory))
    return html.escape(path.as_posix())


def render(report: Report, directory: str | os.PathLike) -> str:
    """The report as an HTML string; figure paths are written relative to ``directory``."""
    directory = Path(directory)
    parts = [f"<h1>{html.escape(report.title)}</h1>"]
    if report.subtitle:
        parts.append(f'<p class="subtitle">{html.escape(report.subtitle)}</p>')
    for s in report.sections:
        parts.append(f"<h2>{html.escape(s.title)}</h2>")
        parts += [f"<p>{html.escape(p)}</p>" for p in s.paragraphs]
        parts += [_verdict_html(v) for v in s.verdicts]
        parts += [_table_html(c, t, s.float_format) for c, t in s.tables]
        parts += [f'<figure><img src="{_figure_src(f, directory)}" alt="{html.escape(c)}">'
                  f"<figcaption>{html.escape(c)}</figcaption></figure>" for c, f in s.figures]
    body = "\n".join(parts)
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{html.escape(report.title)}</title>'
            f"<style>{_STYLE}</style></head>\n<body>\n{body}\n<script>{_CHECK_SCRIPT}</script>\n</body></html>\n")


def write_report(report: Report, path: str | os.PathLike) -> Path:
    """Write ``report`` to ``path`` (e.g. ``DIR/report.html``) atomically; missing figures are an error.

    Raises FileNotFoundError naming the first figure that does not exist, so that a report never refers to a PNG
    that was not written.
    """
    path = Path(path)
    for s in report.sections:
        for caption, fig in s.figures:
            full = Path(fig) if Path(fig).is_absolute() else path.parent / fig
            if not full.is_file():
                raise FileNotFoundError(f"report figure '{caption}': {full} does not exist")
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(render(report, path.parent), encoding="utf-8")
    os.replace(tmp, path)
    return path


def read_render_check(dom: str) -> dict[str, int | str]:
    """The counts the page's script wrote into ``<body data-*>``, parsed from a browser's dumped DOM.

    Keys: figures, figures-shown, tables, cells, cells-empty (ints) and checked ('yes' once the script ran); an empty
    dict when the script did not run (e.g. the browser dumped the page before its load event).
    """
    m = re.search(r"<body([^>]*)>", dom)
    if not m:
        return {}
    attrs = dict(re.findall(r'data-([a-z-]+)="([^"]*)"', m.group(1)))
    return {k: (int(v) if v.isdigit() else v) for k, v in attrs.items()}
