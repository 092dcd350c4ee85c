"""The command's help: every option of every verb says what it does; ``drumgen sweep --help``
gives the ``--vary`` grammar with examples; ``sweep collect|status|carry`` have their own
arguments, and the README's forms still parse."""

from __future__ import annotations

import argparse

import pytest

from drumgen.cli import SWEEP_ACTIONS, build_parser, sweep_action_parser


def _parsers() -> dict[str, argparse.ArgumentParser]:
    out: dict[str, argparse.ArgumentParser] = {}

    def walk(name: str, p: argparse.ArgumentParser) -> None:
        out[name] = p
        for a in p._actions:
            if isinstance(a, argparse._SubParsersAction):
                for sub_name, sub in a.choices.items():
                    walk(f"{name} {sub_name}".strip(), sub)

    walk("", build_parser())
    for action in SWEEP_ACTIONS:
        out[f"sweep {action}"] = sweep_action_parser(action)
    return out


def test_every_option_and_argument_has_help() -> None:
    missing = []
    for name, p in _parsers().items():
        for a in p._actions:
            if isinstance(a, argparse._HelpAction | argparse._VersionAction | argparse.
                          _SubParsersAction) or a.help == argparse.SUPPRESS:
                continue
            if not a.help or len(a.help) < 10:
                missing.append(f"drumgen {name}: {a.option_strings or a.dest}")
    assert missing == []
    for verb in ("scene", "settle", "deck", "run", "observe", "compare", "bench", "sweep",
                 "demo"):
        assert verb in _parsers()


def test_sweep_help_gives_the_vary_grammar_with_examples(capsys: pytest.CaptureFixture[str]
                                                          ) -> None:
    with pytest.raises(SystemExit):
        build_parser().parse_args(["sweep", "--help"])
    text = capsys.readouterr().out
    for part in ("KEY=V1,V2,...", "KEY1+KEY2=A1:B1,A2:B2,...", "froude", "revolutions",
                 "examples:", "--vary froude=1e-4,1e-3,1e-2 --out sw/",
                 "drumgen sweep --resume sw/", "drumgen sweep collect sw/",
                 "drumgen sweep status sw/", "drumgen sweep carry sw/ --to keep/",
                 "--force", "holds another sweep", "changes nothing simulated"):
        assert part in text, part


@pytest.mark.parametrize("action", SWEEP_ACTIONS)
def test_sweep_actions_name_their_own_arguments(action: str,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        build_parser().parse_args(["sweep", action, "--help"])
    text = capsys.readouterr().out
    assert text.startswith(f"usage: drumgen sweep {action}")
    assert "DIR" in text
    assert "the sweep folder" in text
    assert ("--to DEST" in text) is (action == "carry")
    assert ("--jobs J" in text) is (action == "status")
    assert "--vary" not in text


@pytest.mark.parametrize(("argv", "expected"), [
    (["sweep", "s.toml", "--vary", "froude=1e-4,1e-3", "--out", "sw"],
     {"scene": "s.toml", "vary": ["froude=1e-4,1e-3"], "out": "sw", "dir": None}),
    (["sweep", "--resume", "sw", "--jobs", "2"], {"scene": None, "resume": "sw", "jobs": 2}),
    (["sweep", "collect", "sw"], {"scene": "collect", "dir": "sw", "out": None}),
    (["sweep", "collect", "--out", "sw"], {"scene": "collect", "dir": None, "out": "sw"}),
    (["sweep", "status", "sw", "--jobs", "2", "--runs"],
     {"scene": "status", "dir": "sw", "jobs": 2, "runs": True, "json": False}),
    (["sweep", "carry", "sw", "--to", "keep"], {"scene": "carry", "dir": "sw", "to": "keep"}),
])
def test_readme_forms_still_parse(argv: list[str], expected: dict) -> None:
    ns = build_parser().parse_args(argv)
    assert ns.command == "sweep:main"
    for key, value in expected.items():
        assert getattr(ns, key) == value, key


def test_sweep_action_errors_are_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        build_parser().parse_args(["sweep", "carry", "sw"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "--to" in err
