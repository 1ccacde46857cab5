"""The one reader of the text files a user gives breakmat: every CSV and TOML file.

:func:`read_text` returns the text of a file, or raises one :class:`ValueError` that names the
file and says what it is instead of the text asked for:

- a path that does not exist, or a folder (``... is a folder, not a CSV file``);
- UTF-16 or UTF-32 text (a byte-order mark: what Windows editors call "Unicode");
- a binary file (a NUL byte, or bytes that are not UTF-8 with more than :data:`BINARY_SHARE`
  of control bytes among them);
- text that is not UTF-8 (``byte 12 is 0xe9``: e.g. Latin-1);
- a file that cannot be read (no permission ...).

A UTF-8 byte-order mark (Excel's "CSV UTF-8") is dropped. Line ends are translated as
:func:`open` does (``newline=None``: ``\\r\\n`` and ``\\r`` become ``\\n``), or kept
(``newline=""``). :func:`check_file` is the same test of the path without reading it.
An empty file gives ``""``: the caller says what it needed (a header line, a table).
"""

from __future__ import annotations

import codecs
from pathlib import Path

__all__ = ["BINARY_SHARE", "check_file", "describe", "read_text"]

#: The share of control bytes (other than tab, line feed, carriage return, form feed) beyond
#: which a file that is not UTF-8 is binary, not text in another encoding.
BINARY_SHARE = 0.05

_WHITESPACE = frozenset(b"\t\n\r\f")
_WIDE_BOMS = (
    (codecs.BOM_UTF32_LE, "UTF-32"),  # before UTF-16 LE, which it starts with
    (codecs.BOM_UTF32_BE, "UTF-32"),
    (codecs.BOM_UTF16_LE, "UTF-16"),
    (codecs.BOM_UTF16_BE, "UTF-16"),
)


def check_file(path, what: str = "file", kind: str = "text file") -> Path:
    """``path`` as a Path; ValueError ``<what> '<path>' does not exist`` or ``... is a folder,
    not a <kind>``."""
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{what} {str(path)!r} is a folder, not a {kind}")
    if not path.is_file():
        raise ValueError(f"{what} {str(path)!r} does not exist")
    return path


def describe(data: bytes) -> str | None:
    """What ``data`` is when it is not UTF-8 text (``"UTF-16 text"``, ``"a binary file"``,
    ``"not UTF-8 text (byte 3 is 0xe9)"``), or None when it is (a UTF-8 BOM allowed)."""
    for bom, name in _WIDE_BOMS:
        if data.startswith(bom):
            return f"{name} text (it starts with a {name} byte-order mark)"
    if b"\0" in data:
        return "a binary file"
    try:
        data.decode("utf-8")
    except UnicodeDecodeError as exc:
        head = data[:65536]
        control = sum(1 for b in head if b < 32 and b not in _WHITESPACE)
        if control > BINARY_SHARE * len(head):
            return "a binary file"
        return f"not UTF-8 text (byte {exc.start} is 0x{data[exc.start]:02x})"
    return None


def read_text(path, what: str = "file", kind: str = "text file", newline: str | None = None) -> str:
    """The text of the UTF-8 file ``path`` (module docstring); ``what`` names it in a message
    (``"sieve file"``, ``"config file"``), ``kind`` is what it should be (``"CSV file"``)."""
    path = check_file(path, what, kind)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ValueError(f"{what} {str(path)!r} cannot be read: {exc.strerror or exc}") from exc
    bad = describe(data)
    if bad is not None:
        if bad.startswith("not UTF-8"):
            tail = "; save it as UTF-8"
        elif bad.startswith("a binary"):
            tail = f", not UTF-8 text (not a {kind})"
        else:
            tail = ", not UTF-8 text; save it as UTF-8"
        raise ValueError(f"{what} {str(path)!r} is {bad}{tail}")
    text = data.decode("utf-8-sig")
    if newline is None:
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    return text
