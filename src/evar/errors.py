"""Domain errors, and the checks of config values that raise them. The CLI turns any
:class:`EvarError` into one line on stderr and exit code 2."""

import dataclasses
import math
import types
import typing


class EvarError(Exception):
    """Base class of every error a user can cause (bad input, bad config, bad file)."""


class ConfigError(EvarError, ValueError):
    """A configuration value or argument is invalid; the message names it and the fix."""


class UnknownNameError(EvarError, KeyError):
    """A name (fusion rule, category, agent, ...) is not in its registry."""

    def __init__(self, kind: str, name: str, valid: list[str] | tuple[str, ...]) -> None:
        self.kind, self.name, self.valid = kind, name, tuple(valid)
        super().__init__(f"unknown {kind} {name!r}; valid: {', '.join(self.valid)}")

    def __str__(self) -> str:  # KeyError quotes its message; keep it readable
        return str(self.args[0])

    def __reduce__(self) -> tuple[type, tuple[str, str, tuple[str, ...]]]:
        """Rebuild from the three arguments (raised in a worker process, it reaches the
        parent whole)."""
        return type(self), (self.kind, self.name, self.valid)


class DataFileError(EvarError):
    """A data file (episodes, shard, checkpoint) is missing, truncated or malformed."""


def require_fields(config: object, names: tuple[str, ...], *, at_least: float | None = None
                   ) -> None:
    """Raise :class:`ConfigError` for the first field of ``config`` below ``at_least``
    (``None``: not > 0), naming the class, the field and its value."""
    for name in names:
        value = getattr(config, name)
        bound = f">= {at_least}" if at_least is not None else "> 0"
        try:
            valid = value >= at_least if at_least is not None else value > 0
        except TypeError:
            valid = False
        if not valid:
            raise ConfigError(f"{type(config).__name__}.{name} must be a number {bound}, "
                              f"got {value!r}")


def _accepts(kind: object, value: object) -> bool:
    """Whether ``value`` is of the annotated type ``kind`` (bool is not a number; floats
    must be finite; ``int`` accepts no float, ``float`` accepts an int)."""
    if typing.get_origin(kind) in (typing.Union, types.UnionType):
        return any(_accepts(k, value) for k in typing.get_args(kind))
    if kind is type(None):
        return value is None
    if kind is bool:
        return isinstance(value, bool)
    if kind is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if kind is float:
        return (isinstance(value, int | float) and not isinstance(value, bool)
                and math.isfinite(value))
    if kind is str:
        return isinstance(value, str)
    if typing.get_origin(kind) is tuple:
        args = typing.get_args(kind)
        return (isinstance(value, tuple | list) and len(value) == len(args)
                and all(_accepts(k, v) for k, v in zip(args, value, strict=True)))
    return True  # other annotations are checked by their own code


def check_field_types(config: object) -> None:
    """Raise :class:`ConfigError` for the first dataclass field whose value is not of its
    annotated type (e.g. ``batch_size: 2.5``, ``seed: abc``, ``bf16: "false"``,
    ``lr: .inf``), naming the class, the field and the value."""
    hints = typing.get_type_hints(type(config))
    for item in dataclasses.fields(config):  # type: ignore[arg-type]
        value = getattr(config, item.name)
        kind = hints[item.name]
        if not _accepts(kind, value):
            name = getattr(kind, "__name__", str(kind))
            raise ConfigError(f"{type(config).__name__}.{item.name} must be {name}"
                              f"{' (finite)' if kind is float else ''}, got {value!r}")

