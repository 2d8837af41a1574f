"""The one error type users see for bad input."""


class InputError(ValueError):
    """Bad input, with a one-line message naming the file, field and value."""


def short(value: object, limit: int = 100) -> str:
    """``repr(value)`` cut to about ``limit`` characters, for error messages.

    A message quotes what was wrong, never a whole 15 MB array.
    """
    text = repr(value)
    if len(text) <= limit:
        return text
    return f"{text[: limit - 15]}... ({len(text)} chars)"


def printable(text: str, limit: int = 60) -> str:
    """``text`` as it may be printed on a terminal: control characters (escape
    sequences, carriage returns) shown escaped, cut to about ``limit``."""
    if not text.isprintable():
        text = repr(text)[1:-1]
    return text if len(text) <= limit else text[: limit - 3] + "..."


def one_line(message: str, limit: int = 400) -> str:
    """An error message as one line of reasonable length (values are quoted
    short where they are made; this is the safety net)."""
    return printable(" ".join(message.split()), limit)
