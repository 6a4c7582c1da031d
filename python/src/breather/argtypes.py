"""The command line's argument types: each turns one option's text into its value, or
refuses it with a message argparse shows as it is (``breather: argument --port: ...``).

Apart from ``cli`` so that the grammar reads as a list of options and these checks read
as a list of checks.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

from breather.protocol import MAX_FRAME_RATE, MAX_SEED, check_style
from breather.sidecar import groups, syllables


def checked(convert: Callable[[str], float], accept: Callable[[float], bool], what: str) -> Callable[[str], float]:
    """An argparse type: `convert` the text, then require `accept` of the number."""
    def parse(value: str) -> float:
        try:
            number = convert(value)
        except ValueError:
            kind = "a number" if convert is float else "a whole number"
            raise argparse.ArgumentTypeError(f"{value!r} is not {kind}") from None
        if not accept(number):
            raise argparse.ArgumentTypeError(f"{value} is not {what}")
        return number
    return parse


positive_number = checked(float, lambda x: 0 < x < float("inf"), "a positive number")
limit = checked(float, lambda x: 0 <= x < float("inf"), "zero or a positive number")
port = checked(int, lambda x: 0 <= x < 65536, "a port number (0..65535)")
fixed_port = checked(int, lambda x: 0 < x < 65536, "a port number (1..65535)")
count = checked(int, lambda x: 1 <= x <= 64, "between 1 and 64")
lookahead = checked(int, lambda x: 0 <= x <= 64, "between 0 and 64")
seed = checked(int, lambda x: 0 <= x <= MAX_SEED, f"a whole number 0..{MAX_SEED}")
fps = checked(float, lambda x: 0 < x <= MAX_FRAME_RATE, f"a frame rate (above 0, up to {MAX_FRAME_RATE})")


def markers(value: str) -> tuple[str, ...]:
    try:
        return groups.parse_markers(value)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def style(value: str) -> str:
    try:
        return check_style(value)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def language(value: str) -> str:
    try:
        syllables.check_language(value)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None
    return value


def setting(value: str) -> tuple[str, float]:
    """``name=value``: a BreatherParams value of ``render --set``."""
    name, sep, number = value.partition("=")
    if not sep or not name.strip().isidentifier():
        raise argparse.ArgumentTypeError(f"{value!r} is not name=value")
    try:
        parsed = float(number)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{name}: {number!r} is not a number") from None
    if parsed != parsed or parsed in (float("inf"), float("-inf")):
        raise argparse.ArgumentTypeError(f"{name}: {number!r} is not a finite number")
    return name.strip(), parsed
