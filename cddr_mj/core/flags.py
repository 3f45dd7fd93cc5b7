"""Command-line options derived from the configuration dataclasses: every field declared
with `config.option(default, "--flag", help)` becomes that flag, its default shown from
the field and applied by the dataclass itself (the flag's own default is None: "not given").
Shared by `run`, `tune` and the subcommands."""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import re
import sys
from pathlib import Path
from typing import Any, Iterable

from cddr_mj.core.documents import read_document
from cddr_mj.core.errors import ConfigError, check_number


class Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, no usage dump
        raise ConfigError(f"{message} (see --help)")


def _typed(fn, what: str):
    """An argparse type that reports a bad value in one line naming what was expected."""

    def conv(text):
        try:
            return fn(text)
        except (ValueError, TypeError, RecursionError) as exc:  # RecursionError: JSON nested too deep
            raise argparse.ArgumentTypeError(str(exc) or f"expected {what}, got {text!r}") from None

    conv.__name__ = what
    return conv


def finite_float(flag: str):
    """A float flag refused at parse time, by its flag's name, unless finite."""

    def conv(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        try:
            check_number(flag, v)
        except ConfigError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        return v

    conv.__name__ = "number"
    return conv


def out_dir(text: str) -> Path:
    """--out: a directory; an empty value is refused rather than meaning the current one."""
    if not str(text).strip():
        raise argparse.ArgumentTypeError("--out is empty; name a directory (default: runs)")
    return Path(text)


def integer(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None


def field_parser(f: dataclasses.Field, flag: str | None = None):
    """How to read a value of field `f` from text."""
    meta = f.metadata
    if meta.get("parse") is not None:
        return _typed(meta["parse"], meta.get("metavar") or f.name)
    default = f.default
    if isinstance(default, bool):
        return _typed(_bool, "true or false")
    if isinstance(default, int):
        return integer
    if isinstance(default, float):
        return finite_float(flag or f.name)
    if isinstance(default, tuple):
        return _typed(json_tuple, "a JSON list")
    return str


def _bool(text: str) -> bool:
    t = str(text).strip().lower()
    if t in ("1", "true", "yes", "on"):
        return True
    if t in ("0", "false", "no", "off"):
        return False
    raise ValueError(f"expected true or false, got {text!r}")


def json_tuple(text: str):
    def tup(x):
        return tuple(tup(v) for v in x) if isinstance(x, list) else x

    return tup(json.loads(text))


def flag_fields(classes: Iterable[type]) -> dict[str, list[tuple[type, dataclasses.Field]]]:
    """flag -> the (class, field) pairs it sets, over the given dataclasses."""
    out: dict[str, list] = {}
    for cls in classes:
        if cls is None:
            continue
        for f in dataclasses.fields(cls):
            flag = f.metadata.get("flag")
            if flag:
                out.setdefault(flag, []).append((cls, f))
    return out


def add_flags(group, classes: Iterable[type], done: set[str]) -> None:
    """Add each flag of the classes' fields once (a flag shared by several classes sets the
    field in each: --lam sets SMC's and Fuzzy-SMC's lambda)."""
    for flag, pairs in flag_fields(classes).items():
        if flag in done:
            continue
        done.add(flag)
        cls, f = pairs[0]
        meta = f.metadata
        defaults = sorted({repr(p.default) if not isinstance(p.default, tuple) else ",".join(map(str, p.default))
                           for _, p in pairs})
        owners = ", ".join(sorted({c.__qualname__ for c, _ in pairs}))
        help_text = f"{meta.get('help', '')} (default: {' / '.join(defaults)}; {owners})"
        if meta.get("repeat"):
            group.add_argument(flag, dest=_dest(flag), action="append", type=field_parser(f, flag), default=None,
                               metavar=meta.get("metavar") or f.name.upper(), help=meta.get("help", "").replace("%", "%%"))
        elif meta.get("negate"):
            group.add_argument(flag, dest=_dest(flag), action="store_const", const=False, default=None, help=meta.get("help", ""))
        elif isinstance(f.default, bool):
            group.add_argument(flag, dest=_dest(flag), action="store_const", const=True, default=None, help=meta.get("help", ""))
        else:
            group.add_argument(flag, dest=_dest(flag), type=field_parser(f, flag), default=None, choices=meta.get("choices"),
                               metavar=meta.get("metavar") or ("{" + ",".join(meta["choices"]) + "}" if meta.get("choices")
                                                               else f.name.upper()),
                               help=help_text.replace("%", "%%"))


def _dest(flag: str) -> str:
    return "opt_" + flag.lstrip("-").replace("-", "_")


def given(args: argparse.Namespace, cls: type | None) -> dict[str, Any]:
    """The fields of `cls` whose flags were given on the command line."""
    if cls is None:
        return {}
    out = {}
    for f in dataclasses.fields(cls):
        flag = f.metadata.get("flag")
        if flag:
            v = getattr(args, _dest(flag), None)
            if v is not None:
                out[f.name] = tuple(v) if isinstance(v, list) else v
    return out


_NEG = re.compile(r"^-(\d|\.\d)")


def join_negative_values(argv: list[str], parser: argparse.ArgumentParser) -> list[str]:
    """`--target -0.2,0.1` -> `--target=-0.2,0.1`: a value that starts with a minus sign is
    a value, not an option, after an option that takes one."""
    takes_value = set()
    stack = [parser]
    while stack:
        p = stack.pop()
        for a in p._actions:
            if a.option_strings and a.nargs is None and not isinstance(a, (argparse._StoreConstAction, argparse._HelpAction)):
                takes_value.update(a.option_strings)
            if isinstance(a, argparse._SubParsersAction):
                stack.extend(a.choices.values())
    out, i = [], 0
    while i < len(argv):
        tok = argv[i]
        if tok in takes_value and i + 1 < len(argv) and _NEG.match(argv[i + 1]):
            out.append(f"{tok}={argv[i + 1]}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


def parse_assignments(items: list[str] | None) -> dict[str, dict[str, str]]:
    """--set NAME.FIELD=VALUE ... -> {NAME: {FIELD: 'VALUE'}}."""
    out: dict[str, dict[str, str]] = {}
    for item in items or []:
        m = re.match(r"^([A-Za-z_]\w*)\.([A-Za-z_]\w*)=(.*)$", item)
        if not m:
            raise ConfigError(f"--set expects NAME.FIELD=VALUE (e.g. smc.lam=0.7), got {item!r}")
        out.setdefault(m.group(1), {})[m.group(2)] = m.group(3)
    return out


def read_params_file(path: Path | None) -> dict[str, dict[str, Any]]:
    """--params F.json or F.toml: {NAME: {FIELD: value}}."""
    if path is None:
        return {}
    data = read_document(path, "--params")
    if not isinstance(data, dict) or not all(isinstance(v, dict) for v in data.values()):
        raise ConfigError(f"--params {path} must map each controller or plant name to a table of fields")
    return data


def typed_values(cls: type | None, owner: str, values: dict[str, Any]) -> dict[str, Any]:
    """Values from --set (text) or a params file (JSON) converted to the field types of `cls`."""
    if cls is None:
        if values:
            raise ConfigError(f"{owner} takes no parameters, got {', '.join(values)}")
        return {}
    fields = {f.name: f for f in dataclasses.fields(cls)}
    out = {}
    for k, v in values.items():
        if k not in fields:
            raise ConfigError(f"{owner} has no parameter {k!r}; it has {', '.join(fields) or 'none'}")
        if isinstance(v, str) and not (isinstance(fields[k].default, str) and not fields[k].metadata.get("parse")):
            try:
                v = field_parser(fields[k], f"{owner}.{k}")(v)
            except argparse.ArgumentTypeError as exc:
                raise ConfigError(f"{owner}.{k}: {exc}") from None
        elif isinstance(v, list):
            v = json_tuple(json.dumps(v))
        out[k] = v
    return out


MAX_MESSAGE = 1000  # characters of a one-line error (the longest we write: about 460); beyond, an echoed value is cut


def print_error(prog: str, kind: str, message: str) -> None:
    """One line on stderr (a value echoed in it is cut past MAX_MESSAGE characters);
    survives a closed stderr."""
    message = " ".join(str(message).split("\n"))
    if len(message) > MAX_MESSAGE:
        message = f"{message[:MAX_MESSAGE - 60]}… (cut: {len(message)} characters in all)"
    safe_print_err(f"{prog}: {kind}: {message}")


def safe_print_err(line: str) -> None:
    """One line to stderr (an error's, or a note such as `[video] ...`); a closed stderr loses it."""
    try:
        print(line, file=sys.stderr)
    except (OSError, ValueError):
        pass


def safe_print(*lines: str) -> None:
    """Print to stdout; a closed (`>&-`: sys.stdout is None) or full stdout loses only the
    echo (stdout then goes to /dev/null)."""
    if sys.stdout is None:
        return
    try:
        for ln in lines:
            print(ln)
        sys.stdout.flush()
    except (BrokenPipeError, OSError, ValueError):
        try:
            sys.stdout = open(os.devnull, "w")
        except OSError:
            pass


class TolerantStream:
    """A stdout that a reader closing its pipe, or a full disk, cannot break: the first
    failed write or flush points the descriptor at /dev/null and drops the rest (a user's
    controller printing each sample then does not fail its run)."""

    def __init__(self, stream):
        self._stream = stream

    def _drop(self) -> None:
        try:
            null = os.open(os.devnull, os.O_WRONLY)
            os.dup2(null, self._stream.fileno())  # the original stream's last flush lands there too
            os.close(null)
        except (OSError, ValueError, AttributeError):
            pass
        self._stream = open(os.devnull, "w")

    def write(self, text: str) -> int:
        try:
            return self._stream.write(text)
        except (OSError, ValueError):
            self._drop()
            return len(text)

    def flush(self) -> None:
        try:
            self._stream.flush()
        except (OSError, ValueError):
            self._drop()

    def __getattr__(self, name):
        return getattr(self._stream, name)


def tolerant_stdout() -> None:
    """In a command's main process (before any worker forks): stdout as a TolerantStream."""
    if sys.stdout is not None and not isinstance(sys.stdout, TolerantStream):
        sys.stdout = TolerantStream(sys.stdout)
