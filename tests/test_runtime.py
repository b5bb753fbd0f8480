"""hil_bridge.runtime: the slots constructor builds what the dataclass's own __init__ builds."""

from __future__ import annotations

import dataclasses
import math

import pytest

from fcc.control.setpoint import Actuators
from fcc.nav_state import NavState
from hil_bridge.contract import ActuatorCommand, SensorSample
from hil_bridge.runtime import slots_constructor


@pytest.mark.parametrize(
    "cls, values",
    [
        (SensorSample, (4000, (0.0, -0.0, -9.8), (math.nan, 1.0, 2.0), (0.2, 0.0, 0.4), 1013.25, 5.0, 15.0, 0.0,
                        0x1FFF, True, 7)),
        (ActuatorCommand, (2**63, 0.1, -0.2, math.inf, -1.0, True, False)),
        (NavState, (8000, (1.0, 2.0, 3.0), (0.1, 0.2, 0.3), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), True, False)),
        (Actuators, (0.1, -0.2, 0.3, -1.0)),
    ],
)  # fmt: skip
def test_the_same_object_as_the_dataclass_init(cls: type, values: tuple) -> None:
    made = slots_constructor(cls)(*values)
    ref = cls(*values)
    assert type(made) is cls and repr(made) == repr(ref)
    assert made == ref or cls is SensorSample  # (the sample holds a NaN: never equal, its repr is)
    with pytest.raises(dataclasses.FrozenInstanceError):
        made.__setattr__(dataclasses.fields(cls)[0].name, 0)
    with pytest.raises(TypeError):
        slots_constructor(cls)(*values[:-1])  # every field must be given


def test_only_slotted_dataclasses() -> None:
    @dataclasses.dataclass(frozen=True)
    class NoSlots:
        x: float

    @dataclasses.dataclass(frozen=True, slots=True)
    class PostInit:
        x: float

        def __post_init__(self) -> None:
            pass

    for cls in (NoSlots, PostInit):
        with pytest.raises(TypeError):
            slots_constructor(cls)
