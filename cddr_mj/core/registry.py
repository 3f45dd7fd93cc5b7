"""One registry per kind of part: controllers, references (scenarios) and plants.

An entry is a class. Its class attributes say everything other modules need: `name`,
`label`, `color` (RGBA), `Params` (a frozen dataclass of its options, or None) and, for
controllers, `tunable` (gain -> (low, high) bounds). The built-ins register exactly the
way a user's class does, through `register`; a user's class may instead be named on the
command line as `path/to/file.py:ClassName` or `package.module:ClassName` and is loaded
and registered on first use (`resolve`).
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import sys
from pathlib import Path
from typing import Any

from cddr_mj.core.errors import ConfigError, PluginError

_BUILTIN_MODULES = {"controller": ("cddr_mj.control.controllers", "cddr_mj.control.model_based"),
                    "reference": ("cddr_mj.control.references",), "plant": ("cddr_mj.sim.plants",)}
_DEFAULT_RGBA = ((0.58, 0.40, 0.74, 1.0), (0.55, 0.34, 0.29, 1.0), (0.89, 0.47, 0.76, 1.0),
                 (0.50, 0.50, 0.50, 1.0), (0.74, 0.74, 0.13, 1.0), (0.09, 0.75, 0.81, 1.0))


# what the loop calls on a user's part (its class must have these)
_CONTRACT = {"controller": ("step", "reset"), "plant": ("reset", "hold", "dense"), "reference": ("__call__",)}
_CONTRACT_TEXT = {"controller": "step(obs) and reset(obs) (subclass cddr_mj.Controller for a reset that does nothing)",
                  "plant": "reset(p0), hold(ldot) and dense() (see cddr_mj.plants)",
                  "reference": "__call__(t) -> (pd, pd_dot), arrays (len(t), k) for an array t"}


def _builtin(cls: type, kind: str) -> bool:
    return cls.__module__ in _BUILTIN_MODULES[kind]


def _where(cls: type) -> str:
    """Where a user's class comes from: its file, else its module."""
    f = getattr(sys.modules.get(cls.__module__), "__file__", None)
    return f"{f}:{cls.__name__}" if f else f"{cls.__module__}:{cls.__name__}"


class Registry:
    """Name -> class for one kind of part."""

    def __init__(self, kind: str):
        self.kind = kind
        self._entries: dict[str, type] = {}
        self._specs: dict[str, str] = {}  # loaded spec -> registered name
        self._builtins_loaded = False

    def _builtins(self) -> None:
        if not self._builtins_loaded:
            self._builtins_loaded = True
            for module in _BUILTIN_MODULES[self.kind]:
                importlib.import_module(module)

    def register(self, cls: type, *, replace: bool = False) -> type:
        """Add `cls` under `cls.name`; also usable as a class decorator."""
        name = getattr(cls, "name", None)
        if not isinstance(name, str) or not name.isidentifier():
            raise ConfigError(f"a {self.kind} class needs a `name` that is an identifier, got {name!r} on {cls.__name__}")
        if name in ("both",) or (name in self._entries and self._entries[name] is not cls and not replace):
            raise ConfigError(f"a {self.kind} named {name!r} is already registered ({self._entries.get(name)})")
        old = self._entries.get(name)
        if old is not None and old is not cls and old.__module__ in _BUILTIN_MODULES[self.kind]:
            # a user's class may not shadow a built-in for the rest of the process
            raise ConfigError(f"{cls.__name__} is named {name!r}, the name of a built-in {self.kind}; give it "
                              "another `name`")
        params = getattr(cls, "Params", None)
        if params is not None and not dataclasses.is_dataclass(params):
            raise ConfigError(f"{cls.__name__}.Params must be a dataclass")
        self._entries[name] = cls
        return cls

    def make(self, name: str, *args):
        """An object of the class registered as `name`, made with `args`. A user's class that
        raises in __init__ is named in a PluginError (a ConfigError it raises passes as it is:
        bad input); a built-in's exception passes as it is (a bug of ours)."""
        cls = self.get(name)
        if not _builtin(cls, self.kind):  # what the loop will call: refused before it runs
            missing = [m for m in _CONTRACT[self.kind] if not callable(getattr(cls, m, None))]
            if missing:
                raise ConfigError(f"your {self.kind} {cls.__name__} has no {', '.join(missing)}: a {self.kind} class "
                                  f"needs {_CONTRACT_TEXT[self.kind]}")
        try:
            return cls(*args)
        except ConfigError:
            raise
        except (Exception, SystemExit) as exc:
            if _builtin(cls, self.kind):
                raise
            what = f"exited ({exc.code!r})" if isinstance(exc, SystemExit) else f"raised {type(exc).__name__}: {exc}"
            raise PluginError(f"your {self.kind} {cls.__name__} ({_where(cls)}), in __init__, {what}") from exc

    def names(self) -> tuple[str, ...]:
        self._builtins()
        return tuple(self._entries)

    def __contains__(self, name: str) -> bool:
        self._builtins()
        return name in self._entries

    def get(self, name: str) -> type:
        self._builtins()
        try:
            return self._entries[name]
        except KeyError:
            raise ConfigError(
                f"unknown {self.kind} {name!r}; choose from {','.join(self._entries)} "
                "or name a class as path/to/file.py:ClassName or package.module:ClassName"
            ) from None

    def resolve(self, spec: str) -> str:
        """The registered name for `spec`: a registered name, or a class to load."""
        self._builtins()
        if spec in self._entries:
            return spec
        if ":" not in spec:
            self.get(spec)  # raises the one-line error
        if spec not in self._specs:
            cls = load_class(spec, self.kind)
            self.register(cls, replace=True)
            self._specs[spec] = cls.name
        return self._specs[spec]

    # what other modules ask of an entry
    def label(self, name: str) -> str:
        return str(getattr(self.get(name), "label", name))

    def color(self, name: str) -> tuple[float, float, float, float]:
        c = getattr(self.get(name), "color", None)
        if c is None:
            c = _DEFAULT_RGBA[list(self._entries).index(name) % len(_DEFAULT_RGBA)]
        c = tuple(float(v) for v in c)
        return c if len(c) == 4 else (*c[:3], 1.0)

    def params_class(self, name: str):
        return getattr(self.get(name), "Params", None)

    def default_params(self, name: str):
        cls = self.params_class(name)
        return None if cls is None else cls()

    def make_params(self, name: str, values: dict[str, Any] | None):
        """The entry's Params built from `values` (unknown fields are refused by name)."""
        cls = self.params_class(name)
        values = dict(values or {})
        if cls is None:
            if values:
                raise ConfigError(f"{self.kind} {name!r} takes no parameters, got {', '.join(values)}")
            return None
        known = {f.name for f in dataclasses.fields(cls)}
        bad = sorted(set(values) - known)
        if bad:
            raise ConfigError(f"{self.kind} {name!r} has no parameter {bad[0]!r}; it has {', '.join(sorted(known)) or 'none'}")
        try:
            return cls(**values)
        except ConfigError:
            raise
        except (ValueError, TypeError) as exc:  # a user's Params refusing a value is bad input, not a bug
            raise ConfigError(f"{self.kind} {name!r}: {', '.join(f'{k}={v!r}' for k, v in values.items())}: "
                              f"{exc}") from None

    def tunable(self, name: str) -> dict[str, tuple[float, float]]:
        return {k: (float(a), float(b)) for k, (a, b) in dict(getattr(self.get(name), "tunable", {}) or {}).items()}


def load_class(spec: str, kind: str = "class") -> type:
    """`path/to/file.py:ClassName` or `package.module:ClassName` -> the class."""
    where, _, attr = spec.rpartition(":")
    if not where or not attr:
        raise ConfigError(f"{kind} {spec!r}: expected path/to/file.py:ClassName or package.module:ClassName")
    try:
        if where.endswith(".py") or "/" in where or Path(where).exists():
            path = Path(where).expanduser().resolve()
            if not path.is_file():
                raise ConfigError(f"{kind} {spec!r}: no file {path}")
            mod_name = f"cddr_mj_user_{abs(hash(str(path))):x}"
            module = sys.modules.get(mod_name)
            if module is None:
                s = importlib.util.spec_from_file_location(mod_name, path)
                module = importlib.util.module_from_spec(s)
                sys.modules[mod_name] = module
                try:
                    s.loader.exec_module(module)
                except BaseException:
                    del sys.modules[mod_name]
                    raise
        else:
            module = importlib.import_module(where)
    except ConfigError:
        raise
    except SystemExit as exc:  # the user's module ended the process while loading: it may not
        raise ConfigError(f"{kind} {spec!r}: loading it exited ({exc.code!r}); a module must not call sys.exit "
                          "at import") from None
    except Exception as exc:  # the user's code failed to import: say where, in one line
        raise ConfigError(f"{kind} {spec!r}: loading failed: {type(exc).__name__}: {exc}") from None
    try:
        return getattr(module, attr)
    except AttributeError:
        raise ConfigError(f"{kind} {spec!r}: {where} has no {attr!r}") from None


controllers = Registry("controller")
references = Registry("reference")
plants = Registry("plant")


def register(cls: type) -> type:
    """Register a controller, reference or plant class (chosen by its `kind` attribute)."""
    kind = getattr(cls, "kind", None)
    table = {"controller": controllers, "reference": references, "plant": plants}
    if kind not in table:
        raise ConfigError(f"{cls.__name__} needs kind = 'controller', 'reference' or 'plant'")
    return table[kind].register(cls)


# A plant's role is what its class declares (`ideal`, `forces`: see cddr_mj.plants); these
# are the only readers of those declarations.
def is_ideal(plant: str) -> bool:
    """Whether the registered plant is the ideal model the others are compared with."""
    return bool(getattr(plants.get(plant), "ideal", False))


def has_forces(plant: str) -> bool:
    """Whether the registered plant records cable tensions (drawn in the video)."""
    return bool(getattr(plants.get(plant), "forces", False))


def commands_tensions(controller: str) -> bool:
    """Whether the registered controller commands cable tensions (`output = "tensions"`: the
    model-based ones), which only torque winches take."""
    return getattr(controllers.get(controller), "output", "velocity") == "tensions"


def ideal_plant() -> str:
    """The registered plant that is the ideal model (the kinematic one)."""
    for n in plants.names():
        if is_ideal(n):
            return n
    raise ConfigError("no registered plant is marked ideal")


def force_plant() -> str:
    """The first registered plant with forces (the physics one)."""
    for n in plants.names():
        if has_forces(n):
            return n
    raise ConfigError("no registered plant has forces")
