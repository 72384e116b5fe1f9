"""argparse types of the command line: numbers checked as they are parsed, each error naming the flag
and the value."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable


def number(name: str, *, allow_zero: bool) -> Callable[[str], float]:
    """argparse type: a finite number > 0 (or >= 0), with an error naming the flag and the value."""
    expected = "a finite number >= 0" if allow_zero else "a positive finite number"

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} = {text!r} is not a number") from None
        if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
            raise argparse.ArgumentTypeError(f"{name} = {text!r} must be {expected}")
        return v

    return parse


def positive(name: str) -> Callable[[str], float]:
    return number(name, allow_zero=False)


def non_negative(name: str) -> Callable[[str], float]:
    return number(name, allow_zero=True)


def whole(name: str, *, least: int) -> Callable[[str], int]:
    """argparse type: a whole number >= `least`, with an error naming the flag and the value."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} = {text!r} is not a whole number") from None
        if v < least:
            raise argparse.ArgumentTypeError(f"{name} = {v} must be >= {least}")
        return v

    return parse
