"""What a process does once before its hot loop (the plant's steps, the FCC's cycles): nothing of the link itself.

Everything allocated at start-up (modules, dialect tables, the model, parameter tables) is moved out of the garbage
collector's sight with ``gc.freeze``: its collections then walk only what the loop allocates, instead of every
object of numpy, scipy and pymavlink a few times a second (the collector was about 3 % of the plant's CPU).
"""

from __future__ import annotations

import gc


def prepare_hot_loop() -> None:
    gc.collect()
    gc.freeze()
