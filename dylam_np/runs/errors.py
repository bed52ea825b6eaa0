"""The one exception of bad input: each command prints it as one line, exit code 2."""


class UsageError(Exception):
    """Bad input: reported as one line on stderr with exit code 2."""
