"""The report as one self-contained HTML page (``index.html``): every table and figure of a store,
a renderer of the report model (:mod:`sparsescan.experiments.report_model`).

The page needs nothing beside itself: figures are embedded as ``data:`` URIs, the style sheet is
inline, there is no script. Each spec is a section with links to the previous and next one and
back to the contents. A preset's tables are laid out as the paper's (ours, the paper's value, the
difference) wherever the paper gives a value, and as our values alone where it gives none; every
spec's results per cell (mean PSNR, gain over the grid, achieved ratio, times, field metrics
where the trials carry them) follow, open for an experiment that is no preset, folded for a preset
(whose paper-layout tables come first).

Everything read from the store (names, labels, notes) is HTML-escaped.
"""

from __future__ import annotations

import base64
import os
from collections.abc import Mapping, Sequence
from html import escape
from pathlib import Path

from .._version import __version__
from .cells import UNKNOWN_WORDS, CellResult, cell_columns, cell_value, shown_value
from .comparison import ComparisonTable
from .report_model import Report, SpecReport

_STYLE = """
body { font-family: system-ui, -apple-system, "Segoe UI", "DejaVu Sans", sans-serif; margin: 0 auto;
       max-width: 1180px; padding: 0 1.2em 3em; color: #1d2327; background: #fff; line-height: 1.4; }
h1 { margin: 0.8em 0 0.2em; } h2 { margin-top: 2.2em; border-bottom: 2px solid #d0d7de; padding-bottom: 0.2em; }
h3 { margin: 1.6em 0 0.3em; font-size: 1.05em; }
nav ul { columns: 2; padding-left: 1.2em; } nav li { margin: 0.15em 0; }
.links { font-size: 0.85em; color: #57606a; } .links a { margin-right: 1em; }
.meta, .legend { color: #57606a; font-size: 0.9em; }
.scroll { overflow-x: auto; }
table { border-collapse: collapse; font-size: 0.82em; margin: 0.4em 0 0.8em; }
th, td { border: 1px solid #d0d7de; padding: 0.25em 0.5em; text-align: right; vertical-align: top; white-space: nowrap; }
th { background: #f6f8fa; } td.label, th.label { text-align: left; }
tr.average td { font-weight: 600; background: #fbfbfc; }
.ours { font-weight: 600; display: block; }
.paper { color: #57606a; display: block; } .diff { display: block; font-size: 0.92em; color: #0550ae; }
.pos { color: #1a7f37; } .neg { color: #cf222e; } .na { color: #8c959f; }
figure { margin: 0.8em 0 1.4em; } figure img { max-width: 100%; height: auto; border: 1px solid #eaeef2; }
figcaption { font-size: 0.8em; color: #57606a; }
details { margin: 0.6em 0 1em; } summary { cursor: pointer; font-weight: 600; }
ul.notes { font-size: 0.88em; color: #32383f; }
"""


def _e(text) -> str:
    return escape(str(text), quote=True)


def _number(value, digits: int, *, signed: bool = False) -> str:
    if value is None:
        return '<span class="na">N/A</span>'
    return f"{value:+.{digits}f}" if signed else f"{value:.{digits}f}"


def _signed_class(value) -> str:
    return "" if value is None or value == 0 else (" pos" if value > 0 else " neg")


def data_uri(path: str | os.PathLike[str]) -> str:
    """A PNG file as a ``data:`` URI.

    Parameters
    ----------
    path
        The PNG.

    Returns
    -------
    str
        ``data:image/png;base64,...``.
    """
    return "data:image/png;base64," + base64.b64encode(Path(path).read_bytes()).decode("ascii")


def comparison_table_html(table: ComparisonTable) -> str:
    """A paper-layout table: our value, the paper's and the difference per cell, or our values
    alone where the paper gives none (a table without any paper value says so).

    Parameters
    ----------
    table
        The comparison table.

    Returns
    -------
    str
        An HTML ``<table>`` with its caption and notes (every text escaped).
    """
    paper = table.has_published
    words = UNKNOWN_WORDS.get(table.unknown, table.unknown)
    parts = [f"<h3>{_e(table.title)}</h3>",
             f'<p class="legend">Unknown pixels: <b>{_e(table.unknown)}</b> ({_e(words)}). '
             + (f"Each cell: ours (bold), the paper's value where it gives one, ours minus the paper's; "
                f"{_e(table.unit)}."
                if paper else f"Our values, {_e(table.unit)}; the paper gives no value for this table.") + "</p>",
             '<div class="scroll"><table>', "<thead><tr><th class=\"label\">image</th><th class=\"label\">method</th>"
             + "".join(f"<th>{_e(c)}</th>" for c in table.columns) + "</tr></thead><tbody>"]
    flagged = False
    for image, method, row in table.laid_out():
        average = table.is_summary(image)
        cells = []
        for c in row:
            if c is None:
                cells.append("<td></td>")
                continue
            text = f'<span class="ours">{_number(c.ours, table.digits)}</span>'
            if c.published is not None:
                mark = " †" if "INCONSISTENT" in c.note else ""
                flagged |= bool(mark)
                text += f'<span class="paper">paper {_number(c.published, table.digits)}{mark}</span>'
                if c.difference is not None:
                    text += (f'<span class="diff">'
                             f'{_number(c.difference, table.digits, signed=True)}</span>')
            title = f' title="{_e(c.note)}"' if c.note else ""
            cells.append(f"<td{title}>{text}</td>")
        row_class = ' class="average"' if average else ""
        parts.append(f'<tr{row_class}><td class="label">{_e(image)}</td>'
                     f'<td class="label">{_e(method)}</td>' + "".join(cells) + "</tr>")
    parts.append("</tbody></table></div>")
    if flagged:
        parts.append('<p class="legend">† The paper\'s row repeats another image\'s row digit for digit.</p>')
    return "\n".join(parts)


def cells_table_html(cells: Sequence[CellResult], *, unknown: str, grid_label: str | None) -> str:
    """The per-cell results of one unknown-pixel convention: plain results, no paper column.

    Parameters
    ----------
    cells
        The cells under that convention.
    unknown
        The convention.
    grid_label
        The grid sampler's label, named in the caption as the gains' reference; None where the
        spec has no grid sampler.

    Returns
    -------
    str
        An HTML ``<table>`` (every text escaped).
    """
    columns = cell_columns(cells)
    words = UNKNOWN_WORDS.get(unknown, unknown)
    gain = f" Gain: PSNR minus the grid sampler's ({_e(grid_label)}) in the same cell." if grid_label else ""
    parts = [f'<p class="legend">Unknown pixels: <b>{_e(unknown)}</b> ({_e(words)}). Means over each cell\'s '
             f"stored trials (trials: stored / planned).{gain}</p>",
             '<div class="scroll"><table><thead><tr>'
             + "".join(f'<th class="label">{h}</th>' for h in ("image", "sampler", "reconstructor", "budget"))
             + "<th>ξ</th><th>trials</th>" + "".join(f"<th>{_e(h)}</th>" for _, h, _ in columns)
             + "</tr></thead><tbody>"]
    for c in cells:
        values = []
        for key, _, fmt in columns:
            value = cell_value(c, key)
            shown = _e(shown_value(c, key, fmt)) if value is not None else f'<span class="na">{shown_value(c, key, fmt)}</span>'
            values.append(f'<td class="{_signed_class(value).strip() if key == "gain" else ""}">{shown}</td>')
        ratio = '<span class="na">infeasible</span>' if c.ratio is None else f"{c.ratio:.4g}"
        parts.append(f'<tr><td class="label">{_e(c.image)}</td><td class="label">{_e(c.sampler)}</td>'
                     f'<td class="label">{_e(c.reconstructor)}</td><td class="label">{_e(c.budget)}</td>'
                     f"<td>{ratio}</td><td>{c.trials}/{c.planned}</td>" + "".join(values) + "</tr>")
    parts.append("</tbody></table></div>")
    return "\n".join(parts)


def _figure_html(path) -> str:
    name = Path(path).name
    return (f'<figure><img src="{data_uri(path)}" alt="{_e(name)}" loading="eager">'
            f"<figcaption>{_e(name)}</figcaption></figure>")


def _section_links(reports: Sequence[SpecReport], index: int, has_table4: bool) -> str:
    links = ['<a href="#top">↑ contents</a>']
    if index > 0:
        previous = reports[index - 1]
        links.append(f'<a href="#spec-{previous.stem}">← {_e(previous.spec.name)}</a>')
    if index + 1 < len(reports):
        following = reports[index + 1]
        links.append(f'<a href="#spec-{following.stem}">{_e(following.spec.name)} →</a>')
    elif has_table4:
        links.append('<a href="#table4">Table IV →</a>')
    return '<p class="links">' + "".join(links) + "</p>"


def _spec_section(reports: Sequence[SpecReport], index: int, has_table4: bool, figure_files: Sequence[str]) -> str:
    report = reports[index]
    spec = report.spec
    missing = report.missing
    parts = [f'<section id="spec-{report.stem}">', f"<h2>{_e(spec.name)}</h2>", _section_links(reports, index, has_table4)]
    if spec.description:
        parts.append(f"<p>{_e(spec.description)}</p>")
    parts.append(f'<p class="meta">Trials in the store: {report.stored} of {report.planned} planned'
                 + (f" (<b>{missing} missing</b>: the means are partial)" if missing else "")
                 + (f"; {report.failures} failed (see the store's failures table)" if report.failures else "")
                 + f". Compute: {report.cpu_s:.0f} CPU-seconds over the trials ({report.wall_s:.0f} s of trial wall "
                 f"time). Files: {_e(report.stem)}.*</p>")
    if report.layout_note:
        parts.append(f'<p class="meta"><b>{_e(report.layout_note)}</b></p>')
    for table in report.tables:
        parts.append(comparison_table_html(table))
    figures = "\n".join(_figure_html(path) for path in figure_files)
    cells = "\n".join(cells_table_html([c for c in report.cells if c.unknown == unknown], unknown=unknown,
                                       grid_label=report.baseline) for unknown in spec.unknown)
    if report.preset:
        parts.append(figures)
        parts.append("<details><summary>Results per cell (gain over the grid, achieved ratio, times)</summary>"
                     f"{cells}</details>")
    else:
        parts.append("<h3>Results per cell</h3>")
        parts.append(cells)
        parts.append(figures)
    if spec.notes:
        parts.append('<ul class="notes">' + "".join(f"<li>{_e(note)}</li>" for note in spec.notes) + "</ul>")
    parts.append("</section>")
    return "\n".join(parts)


def render_report(report: Report, figures: Mapping[str, Sequence[str]] | None = None) -> str:
    """The page of a report model, with Table IV where the model holds it (a store of presets).

    Parameters
    ----------
    report
        The model (:func:`sparsescan.experiments.report_model.read_report`).
    figures
        Per spec stem, the PNG files of that spec to embed, in order (none: a page of tables).

    Returns
    -------
    str
        One self-contained HTML page (figures embedded as data URIs).
    """
    figures = figures or {}
    reports, table4, store_name = report.specs, report.table4, report.store_name
    contents = []
    for spec_report in reports:
        spec = spec_report.spec
        kind = f"preset {spec.metadata['preset']}" if spec_report.preset else "experiment"
        contents.append(f'<li><a href="#spec-{spec_report.stem}">{_e(spec.name)}</a> '
                        f'<span class="meta">({_e(kind)}; {spec_report.stored}/{spec_report.planned} trials)</span></li>')
    if table4 is not None:
        contents.append('<li><a href="#table4">Table IV</a> <span class="meta">(the memory model, arithmetic)</span></li>')
    body = ['<header id="top"><h1>sparsescan report</h1>',
            f'<p class="meta">Store {_e(store_name)}; {len(reports)} spec(s); written by sparsescan {_e(__version__)}. '
            "Nguyen, Kim, Lee, \u201cAn Efficient Sampling Algorithm With a K-NN Expanding Operator for Depth Data "
            "Acquisition in a LiDAR System\u201d, IEEE TCSVT 2020.</p>",
            "<nav><ul>" + "".join(contents) + "</ul></nav></header>"]
    if not reports:
        body.append("<p>The store holds no spec yet.</p>")
    body += [_spec_section(reports, index, table4 is not None, figures.get(reports[index].stem, ()))
             for index in range(len(reports))]
    if table4 is not None:
        previous = (f'<a href="#spec-{reports[-1].stem}">← {_e(reports[-1].spec.name)}</a>' if reports else "")
        body.append('<section id="table4"><h2>Table IV</h2><p class="links"><a href="#top">↑ contents</a>'
                    f"{previous}</p>{comparison_table_html(table4)}"
                    + "".join(f'<p class="legend">{_e(n)}</p>' for n in table4.notes) + "</section>")
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>sparsescan report{': ' + _e(store_name) if store_name else ''}</title>"
            f"<style>{_STYLE}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n")


__all__ = ["cells_table_html", "comparison_table_html", "data_uri", "render_report"]
