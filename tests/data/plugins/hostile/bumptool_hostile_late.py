"""Its hook outlives the timeout, then registers: the host must refuse the late registration."""

import time

from _basic_shaders import technique

from bumptool import hookimpl

OUTCOME = None  # what register() did, once it was called


@hookimpl
def register_techniques(register):
    global OUTCOME
    time.sleep(1.5)
    try:
        register(technique("late"))
        OUTCOME = "accepted"
    except BaseException as error:  # noqa: BLE001 - the fixture reports whatever happened
        OUTCOME = type(error).__name__
        raise
