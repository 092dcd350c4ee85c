"""The one Jinja environment for deck templates.

Templates live in the repository's top-level ``templates/`` folder (``templates/lammps/``,
``templates/liggghts/``); an installed wheel carries them as ``drumgen/_templates``. A user
template folder, if given, is searched first, so a user template can ``{% extends %}`` ours and
override one block.

Everything from a scene that reaches a deck passes a filter that refuses what could inject a
command: :func:`num` accepts only finite ints and floats (never strings) and prints floats with
17 significant digits; :func:`word` accepts only ``[A-Za-z0-9_.-]`` strings. LAMMPS and LIGGGHTS
treat newline, ``&`` (continuation), ``#`` (comment), ``$`` (variables), ``;`` and quotes
specially; none of them can pass either filter.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import jinja2

from drumgen.core.errors import DrumgenError

_WORD = re.compile(r"^[A-Za-z0-9_.-]{1,128}$")


def builtin_template_dir() -> Path:
    """The templates folder: ``drumgen/_templates`` in a wheel, else the checkout's
    ``templates/``."""
    here = Path(__file__).resolve().parent
    installed = here / "_templates"
    if installed.is_dir():
        return installed
    checkout = here.parent / "templates"
    if checkout.is_dir():
        return checkout
    raise DrumgenError(f"templates: neither {installed} nor {checkout} exists (broken install)")


class DeckValueError(DrumgenError):
    """A value refused on its way into a deck."""


def num(value: object) -> str:
    """A number for a deck: ints as ints, floats with 17 significant digits (exact round trip).
    Strings, bools, NaN and inf are refused."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        import numpy as np

        if isinstance(value, np.integer):
            return str(int(value))
        if isinstance(value, np.floating):
            value = float(value)
        else:
            raise DeckValueError(f"deck value {value!r}: not a number (only numbers reach decks)")
    if isinstance(value, int):
        return str(value)
    if not math.isfinite(value):
        raise DeckValueError(f"deck value {value!r}: not finite")
    return f"{value:.17g}"


def word(value: object) -> str:
    """A bare word for a deck (names, file names): only ``[A-Za-z0-9_.-]``, 1–128 characters."""
    if not isinstance(value, str) or not _WORD.match(value):
        raise DeckValueError(
            f"deck word {value!r}: only letters, digits, '_', '.', '-' may reach a deck")
    return value


def environment(user_dir: Path | None = None) -> jinja2.Environment:
    """The template environment: user folder first (if given), then the built-in templates;
    ``StrictUndefined`` so a missing value is an error, never an empty string."""
    search = []
    if user_dir is not None:
        user_dir = Path(user_dir)
        if not user_dir.is_dir():
            raise DrumgenError(f"--templates: {user_dir} is not a folder")
        search.append(str(user_dir))
    search.append(str(builtin_template_dir()))
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(search),
        undefined=jinja2.StrictUndefined,
        autoescape=False,
        keep_trailing_newline=True,
        trim_blocks=True,
        lstrip_blocks=True,
    )
    env.filters["num"] = num
    env.filters["word"] = word
    return env


def render(template: str, context: dict, user_dir: Path | None = None) -> str:
    """Render ``template`` (e.g. ``"lammps/in.drum.j2"``) with ``context``."""
    try:
        return environment(user_dir).get_template(template).render(**context)
    except jinja2.TemplateNotFound as exc:
        raise DrumgenError(f"template {exc.name!r} not found") from None
    except jinja2.UndefinedError as exc:
        raise DrumgenError(f"template {template}: {exc.message}") from None
