"""The FCC's parameter registry: what a GCS lists, reads and sets with PARAM_* messages.

Each parameter has a name that fits MAVLink's 16-character param_id, a default, a range, a unit and a description.
A value outside its range is refused with ``ParamError`` and the stored value stays as it was. Files use the
``NAME VALUE`` lines of MAVProxy's and QGroundControl's parameter files ('#' starts a comment).
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

PARAM_ID_MAX_LEN = 16  # MAVLink PARAM_VALUE.param_id is char[16]
_NAME_RE = re.compile(r"^[A-Z][A-Z0-9_]*$")


class ParamError(ValueError):
    """A refused parameter operation; the message names the parameter."""


@dataclass(frozen=True, slots=True)
class ParamSpec:
    name: str
    default: float
    min: float
    max: float
    unit: str
    description: str
    integer: bool = False  # sent as MAV_PARAM_TYPE_INT32 rather than REAL32

    def __post_init__(self) -> None:
        if len(self.name) > PARAM_ID_MAX_LEN or not _NAME_RE.match(self.name):
            raise ValueError(f"parameter name {self.name!r}: upper case, digits and _, at most 16 characters")
        if not (self.min <= self.default <= self.max):
            raise ValueError(f"parameter {self.name}: default {self.default} outside [{self.min}, {self.max}]")

    def check(self, value: float) -> float:
        """The value as it would be stored, or ParamError when it is not acceptable."""
        if not isinstance(value, int | float) or isinstance(value, bool) or math.isnan(value):
            raise ParamError(f"{self.name}: {value!r} is not a number")
        if not (self.min <= value <= self.max):
            raise ParamError(f"{self.name}: {value:g} outside [{self.min:g}, {self.max:g}] {self.unit}".rstrip())
        if self.integer:
            if value != int(value):
                raise ParamError(f"{self.name}: {value:g} is not a whole number")
            return float(int(value))
        return float(value)


class ParamRegistry:
    """Parameters in declaration order (the index a GCS sees in PARAM_VALUE.param_index)."""

    def __init__(self, specs: Iterable[ParamSpec]) -> None:
        self._specs: dict[str, ParamSpec] = {}
        for spec in specs:
            if spec.name in self._specs:
                raise ValueError(f"parameter {spec.name} declared twice")
            self._specs[spec.name] = spec
        self._values = {name: float(spec.default) for name, spec in self._specs.items()}
        self._names = list(self._specs)

    def __len__(self) -> int:
        return len(self._specs)

    def __iter__(self) -> Iterator[ParamSpec]:
        return iter(self._specs.values())

    def __contains__(self, name: object) -> bool:
        return name in self._specs

    def spec(self, name: str) -> ParamSpec:
        try:
            return self._specs[name]
        except KeyError:
            raise ParamError(f"{name}: no such parameter") from None

    def index_of(self, name: str) -> int:
        self.spec(name)
        return self._names.index(name)

    def name_at(self, index: int) -> str:
        if not 0 <= index < len(self._names):
            raise ParamError(f"parameter index {index} outside 0..{len(self._names) - 1}")
        return self._names[index]

    def get(self, name: str) -> float:
        return self._values[self.spec(name).name]

    def set(self, name: str, value: float) -> float:
        """Store a checked value and return it; on ParamError nothing changes."""
        stored = self.spec(name).check(value)
        self._values[name] = stored
        return stored

    def values(self) -> dict[str, float]:
        return dict(self._values)

    def load(self, path: Path) -> list[str]:
        """Set every parameter a file names; all lines are checked before any is applied.

        Returns warnings for names this FCC does not have (other autopilots' files are common); raises ParamError
        naming the file and line for a malformed line or a refused value.
        """
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as exc:
            raise ParamError(f"{path}: {exc.strerror}") from None
        staged: dict[str, float] = {}
        warnings: list[str] = []
        for lineno, raw in enumerate(text.splitlines(), 1):
            line = raw.split("#", 1)[0].strip()
            if not line:
                continue
            fields = re.split(r"[\s,]+", line)
            if len(fields) < 2:
                raise ParamError(f"{path}:{lineno}: expected 'NAME VALUE', got {raw.strip()!r}")
            name, text_value = fields[0], fields[1]
            if name not in self._specs:
                warnings.append(f"{path}:{lineno}: unknown parameter {name} ignored")
                continue
            try:
                value = float(text_value)
            except ValueError:
                raise ParamError(f"{path}:{lineno}: {name}: {text_value!r} is not a number") from None
            try:
                staged[name] = self._specs[name].check(value)
            except ParamError as exc:
                raise ParamError(f"{path}:{lineno}: {exc}") from None
        self._values.update(staged)
        return warnings

    def save(self, path: Path) -> None:
        path = Path(path)
        tmp = path.with_suffix(path.suffix + ".tmp")
        tmp.write_text(self.file_text())
        tmp.replace(path)  # a crash mid-write never leaves half a file

    def file_text(self) -> str:
        """The parameter file's text: one ``NAME VALUE  # unit description`` line per parameter."""
        lines = ["# ruav-hil FCC parameters: NAME VALUE"]
        for spec in self._specs.values():
            value = self._values[spec.name]
            shown = f"{int(value)}" if spec.integer else f"{value:.9g}"
            lines.append(f"{spec.name:<16} {shown:>14}  # {spec.unit} {spec.description}".rstrip())
        return "\n".join(lines) + "\n"
