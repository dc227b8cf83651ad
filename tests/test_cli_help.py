"""Every help text of the command line: plain text (no reStructuredText), and every default shown."""

import argparse
import re

import pytest

from mobman.cli import API_FLAGS, build_parser

_MARKUP = re.compile(r"``|:(func|class|meth|mod|data|attr|obj|ref):")


def _parsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """``parser`` and every subcommand's parser below it, by their prog."""
    found = {parser.prog: parser}
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                found |= _parsers(sub)
    return found


def _shows_a_default(action: argparse.Action) -> bool:
    default = action.default
    return not (default is None or default is argparse.SUPPRESS or isinstance(default, bool))


def _problems(parser: argparse.ArgumentParser) -> list[str]:
    """What is wrong with the help of ``parser`` and its subcommands."""
    problems = []
    for prog, p in _parsers(parser).items():
        if _MARKUP.search(p.format_help()):
            problems.append(f"{prog}: reStructuredText in its help: {_MARKUP.search(p.format_help())[0]}")
        for action in p._actions:
            if not action.option_strings or not _shows_a_default(action):
                continue
            formatter = p._get_formatter()
            formatter.add_argument(action)
            if "default" not in formatter.format_help():
                problems.append(f"{prog} {action.option_strings[0]}: its help does not show the default")
    return problems


def test_every_subcommand_help_is_plain_text_and_shows_its_defaults():
    parser = build_parser()
    assert len(_parsers(parser)) >= 9  # mobman and its subcommands
    assert _problems(parser) == []


def test_the_check_finds_markup_and_hidden_defaults():
    bad = argparse.ArgumentParser(prog="bad")
    bad.add_argument("--rate", type=float, default=1000.0, help="see :func:`simulate`")
    sub = bad.add_subparsers().add_parser("sub", help="the ``sub`` command")
    sub.add_argument("--n", type=int, default=3, help="how many")
    found = _problems(bad)
    assert any("bad: reStructuredText" in p for p in found)
    assert "bad --rate: its help does not show the default" in found
    assert "bad sub --n: its help does not show the default" in found


@pytest.mark.parametrize("keyword", sorted(API_FLAGS))
def test_every_flag_an_error_may_name_exists(keyword):
    flags = {f for p in _parsers(build_parser()).values() for a in p._actions for f in a.option_strings}
    assert API_FLAGS[keyword] in flags
