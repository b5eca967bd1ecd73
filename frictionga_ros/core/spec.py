"""A row of the parameter table: its name, default (whose type is the row's type), range or
choices, description and the nodes that take it; the base of every error of bad input
(InputError) and the one every bad value, name or case file raises (ParameterError)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any


class InputError(ValueError):
    """Input the project cannot use (a parameter, a case file, a bag, a sweep's store): the
    message says what is wrong; the commands print it as one line and exit with status 2."""


class ParameterError(InputError):
    """A parameter value, name or case file that the project does not accept."""


@dataclass(frozen=True)
class Spec:
    name: str
    default: Any
    description: str
    lo: float | None = None  # inclusive bounds for numbers
    hi: float | None = None
    choices: tuple[str, ...] = ()
    lo_open: bool = False  # lo itself excluded (dt > 0)
    takes: tuple[str, ...] = ()  # the nodes that declare it (see NODES)
    node_only: bool = False  # a node's own (wall-clock timeouts, paths), not of the run

    @property
    def kind(self) -> type:
        return type(self.default)

    def accepts(self) -> str:
        if self.choices:
            return "one of " + ", ".join(self.choices)
        if self.kind is bool:
            return "true or false"
        if self.kind is str:
            return "a string"
        kind = "an integer" if self.kind is int else "a number"
        if self.lo is None and self.hi is None:
            return kind
        lo = "-inf" if self.lo is None else repr(self.lo)
        hi = "inf" if self.hi is None else repr(self.hi)
        return f"{kind} in {'(' if self.lo_open else '['}{lo}, {hi}]"

    def check(self, value: Any) -> Any:
        """Return ``value`` converted to this parameter's type, or raise ParameterError."""
        kind = self.kind
        bad = ParameterError(f"parameter '{self.name}' = {value!r} is not accepted: "
                             f"it takes {self.accepts()}")
        if kind is bool:
            if isinstance(value, bool):
                return value
            if isinstance(value, str) and value.lower() in ("true", "false"):
                return value.lower() == "true"
            raise bad
        if kind is str:
            if not isinstance(value, str) or (self.choices and value not in self.choices):
                raise bad
            return value
        if isinstance(value, bool):
            raise bad
        try:
            if kind is int:
                if isinstance(value, float) and not value.is_integer():
                    raise bad
                value = int(value)
            else:
                value = float(value)
        except (TypeError, ValueError):
            raise bad from None
        if kind is float and not math.isfinite(value):
            raise bad
        if self.lo is not None and (value < self.lo or (self.lo_open and value == self.lo)):
            raise bad
        if self.hi is not None and value > self.hi:
            raise bad
        return value
