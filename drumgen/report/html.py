"""The Jinja environment of the HTML pages (``templates/html/``): autoescaped (every value is
HTML-escaped unless a template marks it safe), ``StrictUndefined`` (a missing value is an error,
never an empty string), and the images as ``data:`` URIs so that one file is the whole page."""

from __future__ import annotations

import base64
from pathlib import Path
from typing import Any

import jinja2

from drumgen.core.templating import builtin_template_dir


def environment() -> jinja2.Environment:
    """The environment over the built-in templates folder (its ``html/`` pages)."""

    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(builtin_template_dir())),
        autoescape=jinja2.select_autoescape(enabled_extensions=("html", "j2"),
                                            default_for_string=True, default=True),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        trim_blocks=True,
        lstrip_blocks=True,
    )


def data_uri(path: str | Path) -> str:
    """A PNG file as a ``data:image/png;base64,...`` URI."""
    return "data:image/png;base64," + base64.b64encode(Path(path).read_bytes()).decode("ascii")


def render(template: str, **context: Any) -> str:
    """``templates/<template>`` rendered with ``context``."""
    return environment().get_template(template).render(**context)
