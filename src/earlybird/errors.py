"""The one error type users see for bad input."""


class InputError(ValueError):
    """Bad input, with a one-line message naming the file, field and value."""
