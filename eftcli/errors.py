"""Exceptions raised by eftcli.

Every error that a user can cause with bad input derives from :class:`EftError`
(itself a :class:`ValueError`), so a notebook can catch one class and the command
line turns each into a one-line message and exit code 2 in one place
(:mod:`eftcli.cli.main`).  Messages name the file, line, column, key or option.
"""

from __future__ import annotations


class EftError(ValueError):
    """Base class of every input, format or configuration error of eftcli."""


class InputFileError(EftError):
    """An input file is missing, unreadable or not a regular file."""


class FormatError(EftError):
    """A file breaks the format it claims (AT2 header, command file, CSV, flow table)."""


class UnknownFormatError(FormatError):
    """A file matches none of the supported formats; the message lists them."""


class ConfigError(EftError):
    """The system file is invalid: unknown key, bad value or a missing required key."""


class MissingKeyError(ConfigError):
    """A key that the requested step needs is absent from the system file."""


class OptionError(EftError):
    """A command-line option or function argument has an invalid value."""


class OutputExistsError(EftError):
    """An output file exists and overwriting it was not requested (``--force``)."""


class LimitExceededError(EftError):
    """A computed quantity exceeds a safety limit that the user set (e.g. ``--max-force``)."""


class ConvergenceError(EftError):
    """A numerical procedure did not converge (step size, Newton iterations, fit)."""


class DamagedFileError(FormatError):
    """A file eftcli wrote no longer reads back as written (e.g. a campaign file whose
    checksum fails); the message says what can still be recovered."""


class NonFiniteValueError(EftError):
    """A writer was handed NaN or infinity: refused, so that no such value reaches a file."""


#: Characters of offending input quoted in a message (the rest is elided).
QUOTE_LIMIT = 80


def quoted(text: object, limit: int = QUOTE_LIMIT) -> str:
    """``repr`` of ``text`` cut to ``limit`` characters, for quoting bad input in a message.

    A 200 MB line of a damaged file must not become a 200 MB error message: longer
    input is cut and the total length stated, e.g. ``'1111...' (131073 characters)``.
    """
    s = str(text)
    if len(s) <= limit:
        return repr(s)
    return f"{s[:limit]!r}... ({len(s)} characters)"
