"""``.. frfdd-example:: examples/NAME.py`` — run an example while the docs build and show it.

The script runs in a fresh temporary folder with matplotlib's Agg backend; the page gets its
source, what it printed, and its figures: every figure left open and every PNG it wrote
(``:figures:`` names the PNGs to show instead), embedded in the HTML.  An example that fails
fails the build, so every example on the gallery page runs as shown.
"""

from __future__ import annotations

import base64
import contextlib
import io
import os
import runpy
import tempfile
from pathlib import Path

from docutils import nodes
from docutils.parsers.rst import directives
from sphinx.util.docutils import SphinxDirective


def _png_node(data: bytes, alt: str) -> nodes.raw:
    encoded = base64.b64encode(data).decode("ascii")
    return nodes.raw("", f'<p><img src="data:image/png;base64,{encoded}" alt="{alt}" style="max-width:100%"/></p>',
                     format="html")


class Example(SphinxDirective):
    """Run a gallery example and show its code, output and figures."""

    required_arguments = 1
    option_spec = {"figures": directives.unchanged}

    def run(self):
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        script = Path(self.env.srcdir) / self.arguments[0]
        self.env.note_dependency(str(script))
        code = script.read_text()
        printed = io.StringIO()
        plt.close("all")
        here = os.getcwd()
        with tempfile.TemporaryDirectory() as folder:
            os.chdir(folder)
            try:
                with contextlib.redirect_stdout(printed):
                    runpy.run_path(str(script), run_name="__main__")
                wanted = [n.strip() for n in self.options.get("figures", "").split(",") if n.strip()]
                pngs = [Path(folder).rglob(n) for n in wanted] if wanted else [Path(folder).rglob("*.png")]
                written = [p.read_bytes() for group in pngs for p in sorted(group)]
                drawn = []
                for number in plt.get_fignums():
                    buffer = io.BytesIO()
                    plt.figure(number).savefig(buffer, format="png", dpi=90)
                    drawn.append(buffer.getvalue())
                plt.close("all")
            finally:
                os.chdir(here)
        out: list[nodes.Node] = [nodes.literal_block(code, code, language="python")]
        if printed.getvalue().strip():
            text = printed.getvalue().rstrip()
            out.append(nodes.paragraph("", "Output:"))
            out.append(nodes.literal_block(text, text, language="text"))
        for k, png in enumerate(drawn + written):
            out.append(_png_node(png, f"{script.stem} figure {k + 1}"))
        return out


def setup(app):
    app.add_directive("frfdd-example", Example)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
