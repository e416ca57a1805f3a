"""The package layout: lazy top-level import, the flat names as aliases."""
import pathlib
import subprocess
import sys

import pytest

import mitsuba_algebraic


def test_import_loads_no_evidence_tool():
    code = ("import sys, mitsuba as mi; mi.set_variant('llvm_ad_rgb'); import mitsuba_algebraic; "
            "print(sorted(m for m in sys.modules if m.startswith('mitsuba_algebraic.evidence.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_flat_names_are_aliases_of_the_new_modules():
    from mitsuba_algebraic.evidence import reference
    from mitsuba_algebraic.surfaces import presets

    assert mitsuba_algebraic.surfaces.presets is presets and mitsuba_algebraic.evidence.reference is reference
    from mitsuba_algebraic.intersect import methods  # noqa: F401  (the PEP 562 hook serves from-imports too)


def test_unknown_names_raise_attribute_error():
    name = "no_such_module"
    with pytest.raises(AttributeError, match=name):
        getattr(mitsuba_algebraic, name)


def test_no_import_cycle_among_modules_or_subpackages():
    # Static (AST) check of every import in the package, lazy ones included.
    root = pathlib.Path(__file__).resolve().parents[1]
    out = subprocess.run([sys.executable, str(root / "scripts" / "check_cycles.py"), str(root), "--strict-packages"],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stdout
    assert "no module import cycle" in out.stdout
