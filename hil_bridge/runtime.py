"""What a process does once before its hot loop (the plant's steps, the FCC's cycles): nothing of the link itself.

Everything allocated at start-up (modules, dialect tables, the model, parameter tables) is moved out of the garbage
collector's sight with ``gc.freeze``: its collections then walk only what the loop allocates, instead of every
object of numpy, scipy and pymavlink a few times a second (the collector was about 3 % of the plant's CPU).
``slots_constructor`` makes the per-step values cheaper to build.
"""

from __future__ import annotations

import dataclasses
import gc
from collections.abc import Callable
from typing import TypeVar

T = TypeVar("T")


def prepare_hot_loop() -> None:
    gc.collect()
    gc.freeze()


def slots_constructor(cls: type[T]) -> Callable[..., T]:
    """A positional constructor of a frozen, slotted dataclass that sets each field through its slot.

    A frozen dataclass's ``__init__`` sets every field with ``object.__setattr__`` (to get past its own frozen
    ``__setattr__``), which costs about half a microsecond for a handful of fields; the per-step values (a
    sensor sample, an estimate, an answer) are built this way at 250 Hz a vehicle. Every field must be given, in
    field order (no defaults, no ``__post_init__``); the object is the same as ``cls(*values)``'s (tests)."""
    names = [f.name for f in dataclasses.fields(cls)]  # type: ignore[arg-type]
    if getattr(cls, "__slots__", None) != tuple(names) or hasattr(cls, "__post_init__"):
        raise TypeError(f"{cls.__name__}: not a slotted dataclass without __post_init__")
    scope: dict[str, object] = {"_new": object.__new__, "_cls": cls}
    scope.update({f"_set_{n}": getattr(cls, n).__set__ for n in names})
    body = "".join(f"    _set_{n}(o, {n})\n" for n in names)
    exec(f"def make({', '.join(names)}):\n    o = _new(_cls)\n{body}    return o\n", scope)  # noqa: S102
    make = scope["make"]
    make.__qualname__ = make.__name__ = f"new_{cls.__name__}"  # type: ignore[attr-defined]
    return make  # type: ignore[return-value]
