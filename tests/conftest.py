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


@pytest.fixture
def log_messages():
    """``(level, text)`` of every message logged through Mitsuba's logger during the test."""
    class Capture(mi.Appender):
        def __init__(self):
            super().__init__()
            self.messages = []

        def append(self, level, text):
            self.messages.append((level, text))

        def log_progress(self, *args):
            pass

    capture = Capture()
    logger = mi.logger()
    logger.add_appender(capture)
    yield capture.messages
    logger.remove_appender(capture)
