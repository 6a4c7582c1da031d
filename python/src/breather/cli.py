"""The ``breather`` command line: syllable counts and breath groups from the shell.

Each sub-command prints its result on stdout. Bad input (a missing or unreadable file,
text that is not UTF-8, a budget that is not a positive number...) gets one line on
stderr, nothing on stdout, and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import NoReturn, Sequence

from breather import __version__, groups, syllables


class UsageError(Exception):
    """Bad input from the command line; the message is shown as it is."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise UsageError(message)


def _positive_number(value: str) -> float:
    try:
        number = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{value!r} is not a number") from None
    if not number > 0 or number == float("inf"):
        raise argparse.ArgumentTypeError(f"{value} is not a positive number")
    return number


def _limit(value: str) -> float:
    try:
        number = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{value!r} is not a number") from None
    if not number >= 0 or number == float("inf"):
        raise argparse.ArgumentTypeError(f"{value} is not zero or a positive number")
    return number


def _markers(value: str) -> tuple[str, ...]:
    try:
        return groups.parse_markers(value)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def _language(value: str) -> str:
    try:
        syllables.check_language(value)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="breather", description="Speech breathing for virtual characters.")
    parser.add_argument("--version", action="version", version=f"breather {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    count = commands.add_parser("syllables", help="print the syllable count of each word")
    count.add_argument("words", nargs="+", metavar="WORD")
    count.add_argument("--lang", type=_language, default="en", help="language (default en)")

    parse = commands.add_parser("parse", help="split a text into breath groups")
    parse.add_argument("file", nargs="?", default="-", metavar="FILE|-", help="the text (default: stdin)")
    parse.add_argument("--syllables", type=_positive_number, default=14.0, metavar="N",
                       help="lengthUtterance: the syllable budget of a group (default 14)")
    parse.add_argument("--urgency-limit", type=_limit, default=None, metavar="C",
                       help="urgencyLimit in characters (default: twice the budget)")
    parse.add_argument("--markers", type=_markers, default=groups.DEFAULT_MARKERS, metavar="M",
                       help='pause markers in priority order, one character each, \\n for a line break (default "._")')
    parse.add_argument("--lang", type=_language, default="en", help="language (default en)")
    parse.add_argument("--json", action="store_true", help="print one JSON array of groups")
    return parser


def _read_text(name: str) -> str:
    try:
        if name == "-":
            data = sys.stdin.buffer.read()
        else:
            with open(name, "rb") as handle:
                data = handle.read()
    except OSError as error:
        raise UsageError(f"cannot read {name}: {error.strerror or error}") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        where = "standard input" if name == "-" else name
        raise UsageError(f"{where} is not valid UTF-8 (byte {error.start})") from None


def _run_syllables(args: argparse.Namespace) -> str:
    return "".join(f"{word}\t{syllables.count_word(word, args.lang)}\n" for word in args.words)


def _run_parse(args: argparse.Namespace) -> str:
    text = _read_text(args.file)
    limit = args.urgency_limit if args.urgency_limit is not None else 2 * args.syllables
    found = groups.breath_groups(text, args.syllables, limit, args.markers, args.lang)
    if args.json:
        return json.dumps([g.as_dict() for g in found], ensure_ascii=False) + "\n"
    lines = [f"{g.start:>7} {g.end:>7} {g.syllables:>3} {g.brk:<4} {g.spoken}\n" for g in found]
    return "".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        output = {"syllables": _run_syllables, "parse": _run_parse}[args.command](args)
    except UsageError as error:
        print(f"breather: {error}", file=sys.stderr)
        return 2
    sys.stdout.write(output)
    return 0
