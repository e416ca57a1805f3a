import mitsuba as mi
import pytest


@pytest.fixture(scope="session", autouse=True)
def variant_llvm_ad_rgb():
    """Every test runs on ``llvm_ad_rgb`` (single precision, LLVM backend)."""
    mi.set_variant("llvm_ad_rgb")
    import mitsuba_algebraic
    mitsuba_algebraic.register()
    yield "llvm_ad_rgb"


@pytest.fixture
def variant(variant_llvm_ad_rgb):
    return variant_llvm_ad_rgb
