"""Reports: Markdown and self-contained HTML (plots embedded as base64 PNG) from one document
model, with matplotlib (Agg) figures.

- :mod:`drumgen.report.document`: the document model (headings, paragraphs, tables, images)
  and its two renderers (:func:`~drumgen.report.document.to_markdown`,
  :func:`~drumgen.report.document.to_html`);
- :mod:`drumgen.report.figures`: the cross-validation plots (Θ(t) of every engine, surface
  space-time plots of the signed velocity, stacked, force-difference histograms, e(v) curves,
  trajectory divergence, oblique impacts);
- :mod:`drumgen.crossval.report`: the ``drumgen compare`` report (summary table, fidelity tables,
  plots, every check).
"""

from drumgen.report.document import Document, to_html, to_markdown

__all__ = ["Document", "to_html", "to_markdown"]
