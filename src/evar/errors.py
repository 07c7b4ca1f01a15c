"""Domain errors. The CLI turns any :class:`EvarError` into one line on stderr and exit code 2."""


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
