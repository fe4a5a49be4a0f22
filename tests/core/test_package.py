"""ltsc_control.core's public names: each from its one home module, loaded on first use."""

from __future__ import annotations

import importlib
import subprocess
import sys

import ltsc_control.core as core
import pytest


@pytest.mark.parametrize("name", core.__all__)
def test_every_exported_name_is_its_home_modules(name: str) -> None:
    home = importlib.import_module(f"ltsc_control.core.{core._MODULE_OF[name]}")
    value = getattr(core, name)
    assert value is getattr(home, name)
    defined_in = getattr(value, "__module__", None)
    if defined_in is not None and not isinstance(value, (tuple, dict, str, float)):
        assert defined_in == home.__name__, f"{name} is defined in {defined_in}"


def test_star_import_and_unknown_names() -> None:
    namespace: dict[str, object] = {}
    exec("from ltsc_control.core import *", namespace)
    assert set(core.__all__) <= set(namespace)
    with pytest.raises(AttributeError, match="no attribute 'compute_trusted'"):
        _ = core.compute_trusted  # type: ignore[attr-defined]


def test_a_light_module_does_not_load_the_heavy_ones() -> None:
    code = (
        "import sys, ltsc_control.core.errors, ltsc_control.core.params, ltsc_control.core.modes;"
        "print(sorted(m for m in ('pinocchio', 'numba', 'scipy') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
