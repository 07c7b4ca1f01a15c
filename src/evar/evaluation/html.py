"""The static HTML report: tables, figures and filmstrips, no server and no external URLs."""

from __future__ import annotations

import html
from collections.abc import Sequence
from pathlib import Path

from evar.fileio import atomic_write_bytes

STYLE = """
body { font-family: sans-serif; max-width: 1200px; margin: 2em auto; color: #222; }
table { border-collapse: collapse; font-size: 13px; margin: 1em 0; }
th, td { border: 1px solid #bbb; padding: 3px 6px; text-align: right; }
td:first-child, th:first-child { text-align: left; }
tr.paper td { color: #777; font-style: italic; }
img { max-width: 100%; border: 1px solid #ddd; }
figure { margin: 1.5em 0; }
figcaption { font-size: 13px; color: #444; }
"""


def markdown_table(text: str) -> str:
    """An HTML table from a Markdown pipe table (header, separator, rows)."""
    lines = [line.strip().strip("|").split("|") for line in text.strip().splitlines()]
    header, body = lines[0], lines[2:]
    out = ["<table><thead><tr>" + "".join(f"<th>{html.escape(c.strip())}</th>" for c in header)
           + "</tr></thead><tbody>"]
    for row in body:
        cls = ' class="paper"' if "(paper" in row[0] else ""
        out.append(f"<tr{cls}>" + "".join(f"<td>{html.escape(c.strip())}</td>" for c in row)
                   + "</tr>")
    return "".join(out) + "</tbody></table>"


def write_report(out: Path, *, tables: Sequence[tuple[str, str, str]],
                 figures: Sequence[tuple[str, str]],
                 filmstrips: Sequence[tuple[str, str, str]]) -> Path:
    """Write ``out/index.html``.

    Args:
        tables: (title, explanation, Markdown table).
        figures: (file name relative to ``out``, caption).
        filmstrips: (PNG name, GIF name, caption).
    """
    parts = ["<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
             "<title>evar report</title>", f"<style>{STYLE}</style></head><body>",
             "<h1>evar: evidential active recognition</h1>",
             "<p>Results of <code>evar eval</code> on the embedded procedural world. Rows in "
             "grey italics are the paper's, measured on Matterport3D: for orientation only, "
             "not comparable in absolute terms.</p>"]
    for title, explanation, table in tables:
        parts += [f"<h2>{html.escape(title)}</h2>", f"<p>{html.escape(explanation)}</p>",
                  markdown_table(table)]
    if figures:
        parts.append("<h2>Figures</h2>")
    for name, caption in figures:
        parts.append(f"<figure><img src='{html.escape(name)}' alt='{html.escape(caption)}'>"
                     f"<figcaption>{html.escape(caption)}</figcaption></figure>")
    if filmstrips:
        parts.append("<h2>Episodes</h2><p>Each strip shows the T views with the query box "
                     "(yellow); under each view, the top three beliefs (green: the true class) "
                     "and the uncertainty (red), for that view alone and fused over the views "
                     "so far with the reduced Dempster-Shafer rule.</p>")
    for png, gif, caption in filmstrips:
        parts.append(f"<figure><img src='{html.escape(png)}' alt='{html.escape(caption)}'>"
                     f"<figcaption>{html.escape(caption)} (<a href='{html.escape(gif)}'>"
                     "animation</a>)</figcaption></figure>")
    parts.append("</body></html>\n")
    return atomic_write_bytes(out / "index.html", "\n".join(parts).encode())
