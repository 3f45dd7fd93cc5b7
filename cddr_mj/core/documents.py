"""The one reader of the TOML and JSON documents a user hands us (robot files, study specs,
--params, waypoint files): each failure is one ConfigError line naming the file and what
is wrong with it."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path
from typing import Any, Callable

from cddr_mj.core.errors import ConfigError


def read_document(path: str | Path, what: str, fmt: str | None = None,
                  unreadable: Callable[[OSError], str] | None = None) -> Any:
    """The parsed document at `path` ("what path ..." in messages): TOML where `fmt` or the
    suffix says .toml, the text itself for fmt "text", else JSON. `unreadable(exc)` words
    an OSError, when given."""
    p = Path(path)
    fmt = fmt or ("toml" if p.suffix == ".toml" else "json")
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ConfigError(f"{what} {p} is not UTF-8 text" + ("" if fmt == "text" else f" (a {fmt.upper()} file)")) from None
    except OSError as exc:
        raise ConfigError(unreadable(exc) if unreadable else f"cannot read {what} {p}: {exc.strerror}") from None
    if fmt == "text":
        return text
    try:
        return tomllib.loads(text) if fmt == "toml" else json.loads(text)
    except (ValueError, RecursionError) as exc:  # TOMLDecodeError and JSONDecodeError are ValueErrors
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ConfigError(f"{what} {p} is not valid {fmt.upper()}: {why}") from None
