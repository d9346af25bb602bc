"""Never finishes importing (says so on stderr first, for the Ctrl-C test)."""

import sys
import time

sys.stderr.write("hostile_sleep: importing forever\n")
sys.stderr.flush()
while True:
    time.sleep(0.05)
