"""One-line errors for bad user input, shared by every command-line entry point.

Entry points raise :class:`UserError` for input a user can fix (an unknown name, a missing or
foreign checkpoint, a corrupt dataset, an unwritable directory) and wrap their ``main`` in
:func:`exit_on_user_error`, which prints ``error: MESSAGE`` on one line and exits with status 2.
Set the environment variable ``NVAE_TRACEBACK=1`` to get the full traceback instead.
:class:`OneLineArgumentParser` makes argparse's own errors one line too (no usage block).
"""

import argparse
import functools
import os
import sys
from collections.abc import Callable
from typing import TypeVar

TRACEBACK_ENV = "NVAE_TRACEBACK"
EXIT_USER_ERROR = 2

F = TypeVar("F", bound=Callable)


class UserError(Exception):
    """Bad input from the user; the message names the problem and, where there are any, the valid choices."""


def traceback_requested() -> bool:
    """Whether ``NVAE_TRACEBACK`` asks for full tracebacks instead of one-line errors."""
    return os.environ.get(TRACEBACK_ENV, "") not in ("", "0")


def fail(message: str) -> None:
    """Print ``error: MESSAGE`` on one line to stderr and exit with status 2."""
    sys.stderr.write(f"error: {' '.join(str(message).split())}\n")
    raise SystemExit(EXIT_USER_ERROR)


def exit_on_user_error(main: F) -> F:
    """Decorate an entry point: a :class:`UserError` becomes a one-line message and exit status 2."""

    @functools.wraps(main)
    def wrapper(*args, **kwargs):
        try:
            return main(*args, **kwargs)
        except UserError as error:
            if traceback_requested():
                raise
            fail(str(error))

    return wrapper  # type: ignore[return-value]


class OneLineArgumentParser(argparse.ArgumentParser):
    """argparse parser whose errors are one line (``PROG: error: MESSAGE``), exit status 2."""

    def error(self, message: str):  # noqa: D102 - argparse API
        if traceback_requested():
            raise UserError(message)
        self.exit(EXIT_USER_ERROR, f"{self.prog}: error: {message}\n")
