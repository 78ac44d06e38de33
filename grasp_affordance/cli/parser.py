"""The command line's argument parser: a usage mistake is one line on stderr and exit code 2, like every other
bad input, with a pointer to ``--help`` instead of argparse's usage block; and the argument types several
commands share."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from typing import NoReturn


class OneLineParser(argparse.ArgumentParser):
    """``argparse.ArgumentParser`` whose errors are one line (sub-command parsers inherit it)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def on_off(text: str) -> bool:
    """``on`` or ``off`` as a bool."""
    if text not in ("on", "off"):
        raise argparse.ArgumentTypeError(f"expected on or off, got {text!r}")
    return text == "on"


def count_or_all(text: str) -> int | str:
    """A positive count, or ``"all"``."""
    if text == "all":
        return text
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number or 'all', got {text!r}") from None


def explicit_options(
    add_arguments: Callable[[argparse.ArgumentParser], None], argv: Sequence[str]
) -> set[str]:
    """The destinations of the options ``argv`` spells out, for a parser built by ``add_arguments``
    (argparse itself cannot tell a default from a value given equal to it)."""
    bare = OneLineParser(add_help=False)
    add_arguments(bare)
    for action in bare._actions:
        action.default = argparse.SUPPRESS
    return set(vars(bare.parse_args(argv)))


__all__ = ["OneLineParser", "count_or_all", "explicit_options"]
