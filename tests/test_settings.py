"""Tests of ``mitsuba_algebraic.settings``: defaults, override and reset."""
import pytest

from mitsuba_algebraic import settings


def test_defaults_hold_every_setting_as_shipped():
    assert settings.DEFAULTS["DEFAULT_STEP"] == 0.005 and settings.DEFAULTS["MAX_DEGREE"] == 14
    assert all(name.isupper() for name in settings.DEFAULTS)
    assert "DEFAULTS" not in settings.DEFAULTS


def test_override_sets_values_for_the_block_and_restores_them_on_error():
    with pytest.raises(RuntimeError):
        with settings.override(DEFAULT_STEP=0.01, REFINE_ITERATIONS=3):
            assert (settings.DEFAULT_STEP, settings.REFINE_ITERATIONS) == (0.01, 3)
            raise RuntimeError("inside")
    assert (settings.DEFAULT_STEP, settings.REFINE_ITERATIONS) == (0.005, settings.DEFAULTS["REFINE_ITERATIONS"])


def test_override_refuses_an_unknown_name():
    with pytest.raises(ValueError, match="NO_SUCH_SETTING.*accepted: .*MAX_DEGREE"):
        with settings.override(NO_SUCH_SETTING=1):
            pass


def test_reset_restores_the_shipped_values():
    settings.MAX_DEGREE = 3
    try:
        settings.reset()
        assert settings.MAX_DEGREE == settings.DEFAULTS["MAX_DEGREE"] == 14
    finally:
        settings.reset()
