"""nodes/base.py helpers that need no ROS graph."""

from __future__ import annotations

import gc

from ltsc_control.nodes.base import freeze_startup_objects


def test_startup_objects_leave_the_cyclic_collector_and_later_garbage_is_still_collected() -> None:
    class Cycle:
        def __init__(self) -> None:
            self.me = self

    before = gc.get_freeze_count()
    try:
        freeze_startup_objects()
        frozen = gc.get_freeze_count()
        assert frozen > before + 1000  # the interpreter's and the imported modules' objects
        assert len(gc.get_objects(generation=2)) < frozen / 10  # a full pass walks few now
        cycle = Cycle()
        del cycle
        assert gc.collect() >= 1  # a reference cycle made after the freeze is still freed
    finally:
        gc.unfreeze()
