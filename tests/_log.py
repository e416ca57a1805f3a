"""A pytest fixture capturing what Mitsuba's logger prints during a test."""
import mitsuba as mi
import pytest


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
