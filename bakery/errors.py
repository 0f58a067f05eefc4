"""The error hierarchy: everything bakery raises on purpose is a BakeryError."""


class BakeryError(Exception):
    """Base of every error bakery raises deliberately; the CLI maps it to exit code 1."""


class InputError(BakeryError):
    """An input file or array is missing, unreadable or not what the stage needs."""


class OptionError(BakeryError):
    """An option value is out of range or inconsistent with the others."""


class OutputError(BakeryError):
    """An output cannot be written (exists without --overwrite, disk error, ...)."""
