"""Reading a text file a person named: one clear error for missing, unreadable or binary files."""

from __future__ import annotations

from pathlib import Path

from wfdmpc.config.base import UsageError


def read_user_text(path: str | Path, what: str) -> str:
    """The UTF-8 text of ``path``; :class:`UsageError` naming ``what`` and the file otherwise.

    ``what`` says which kind of file was expected (e.g. "scenario file"), so a binary or
    mistaken file gets "PATH: not a scenario file (binary or not UTF-8 text)" instead of a
    UnicodeDecodeError.
    """
    p = Path(path)
    if p.is_dir():
        raise UsageError(f"{p}: is a directory, expected a {what}")
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise UsageError(f"{p}: cannot read the {what}: no such file") from None
    except OSError as err:
        raise UsageError(f"{p}: cannot read the {what}: {err.strerror}") from None
    if b"\x00" in raw:
        raise UsageError(f"{p}: not a {what} (binary data; expected UTF-8 text)")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise UsageError(f"{p}: not a {what} (byte {err.start} is not UTF-8 text)") from None
