"""Every engine shows the face of drumgen.engines.base: the same run signature for all."""

from __future__ import annotations

import inspect

import pytest

from drumgen.engines import DECK_ENGINES, ENGINES, get_engine
from drumgen.engines.base import DeckEngine, Engine, Settler

#: The keyword arguments of Engine.run, in order.
RUN_FACE = [name for name in inspect.signature(Engine.run).parameters if name != "self"]


@pytest.mark.parametrize("name", ENGINES)
def test_every_engine_has_the_engine_face(name: str) -> None:
    engine = get_engine(name)
    assert isinstance(engine, Engine)
    assert name == engine.ENGINE
    params = list(inspect.signature(engine.run).parameters)
    assert params[:len(RUN_FACE)] == RUN_FACE, f"{name}.run: {params}"


@pytest.mark.parametrize("name", DECK_ENGINES)
def test_deck_engines_render_and_write_jobs(name: str) -> None:
    assert isinstance(get_engine(name), DeckEngine)


@pytest.mark.parametrize("name", ["reference", "lammps"])
def test_the_settling_engines_settle(name: str) -> None:
    assert isinstance(get_engine(name), Settler)


def test_the_reference_is_not_a_deck_engine() -> None:
    assert not isinstance(get_engine("reference"), DeckEngine)
