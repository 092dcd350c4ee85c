"""The compare report's HTML from its Jinja template: every block kind, text escaped (code and
bold marked up after escaping), status cells classed, images embedded."""

from __future__ import annotations

import base64
import re
from pathlib import Path

from drumgen.report.document import Document, to_html


def test_document_to_html(tmp_path: Path) -> None:
    png = tmp_path / "f.png"
    png.write_bytes(b"\x89PNG\r\n\x1a\nfake")
    doc = Document("Report <one> & two")
    doc.h(1, "Summary `x`")
    doc.p("a <script>alert(1)</script> with `code` and **bold**")
    doc.ul(["one & only", "`two`"])
    doc.table(["tier", "lammps"], [["1", "passed (3)"], ["4", "underpowered: <b>"]])
    doc.img(png, 'caption "quoted" <x>')
    html = to_html(doc)
    assert html.startswith("<!DOCTYPE html>")
    assert "<title>Report &lt;one&gt; &amp; two</title>" in html
    assert "<h2>Summary <code>x</code></h2>" in html
    assert ("<p>a &lt;script&gt;alert(1)&lt;/script&gt; with <code>code</code> and "
            "<b>bold</b></p>") in html
    assert "<li>one &amp; only</li><li><code>two</code></li>" in html
    assert '<td class="passed">passed (3)</td>' in html
    assert '<td class="underpowered">underpowered: &lt;b&gt;</td>' in html
    assert "<td>1</td>" in html
    (src,) = re.findall(r'src="data:image/png;base64,([^"]+)"', html)
    assert base64.b64decode(src) == png.read_bytes()
    assert 'alt="caption &#34;quoted&#34; &lt;x&gt;"' in html
    assert "<script>" not in html
