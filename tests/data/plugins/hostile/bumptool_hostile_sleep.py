"""Never finishes importing."""

import time

while True:
    time.sleep(0.05)
