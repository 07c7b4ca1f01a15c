"""YAML config files read into config dataclasses: one reader for every config kind."""

from __future__ import annotations

import dataclasses
import difflib
from pathlib import Path
from typing import Any, TypeVar

import yaml

from evar.data import recorded_file
from evar.errors import ConfigError

T = TypeVar("T")


def load_yaml_config(path: str | Path, cls: type[T], **overrides: Any) -> T:
    """Read a YAML mapping into the dataclass ``cls``; ``overrides`` that are not None win.

    A relative path that does not exist here is looked for among the shipped configs
    (``configs/policy/default.yaml`` works from any directory: :func:`recorded_file`).

    Raises:
        ConfigError: for a missing or unreadable file, an unknown key (naming the closest
            valid one) or a bad value (the dataclass's own checks).
    """
    path = recorded_file(path)
    try:
        raw = yaml.safe_load(path.read_text()) or {}
    except FileNotFoundError:
        raise ConfigError(f"{path}: config file does not exist") from None
    except (OSError, UnicodeDecodeError) as error:  # a directory, unreadable, not text
        raise ConfigError(f"{path}: cannot read the config file ({error})") from None
    except yaml.YAMLError as error:
        raise ConfigError(f"{path}: not valid YAML ({_one_line(error)})") from None
    if not isinstance(raw, dict):
        raise ConfigError(f"{path}: expected a mapping of config keys")
    valid = [f.name for f in dataclasses.fields(cls)]  # type: ignore[arg-type]
    for key in raw:
        if key not in valid:
            close = difflib.get_close_matches(str(key), valid, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise ConfigError(f"{path}: unknown config key {key!r}{hint}")
    raw.update({k: v for k, v in overrides.items() if v is not None})
    try:
        return cls(**raw)
    except TypeError as error:
        raise ConfigError(f"{path}: {error}") from None


def _one_line(error: yaml.YAMLError) -> str:
    """A YAML error as one line: what is wrong and where (its message spans several, with
    the offending text and a caret)."""
    problem = getattr(error, "problem", None)
    mark = getattr(error, "problem_mark", None)
    if problem and mark is not None:
        return f"{problem} at line {mark.line + 1}, column {mark.column + 1}"
    return " ".join(str(error).split())
