"""Peak memory of one CLI run, as the child process itself measured it.

The child reports its own high-water mark (VmHWM is per address space and starts afresh at
exec, unlike ru_maxrss, which keeps the forked pytest process's size).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

_WRAPPER = """
import atexit, sys
def _peak():
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            sys.stdout.write("\\nVmHWM " + line.split()[1])
atexit.register(_peak)
sys.argv = ["bumptool", *sys.argv[1:]]
from bumptool.cli import main
main()
"""


def run_cli_with_peak(args: list[str], cwd: Path, env: dict | None = None, timeout: float = 300):
    """Run ``bumptool ARGS``; return (CompletedProcess, peak resident memory in MiB).

    The command's own stdout is kept in ``result.stdout`` (the peak line is removed from it)."""
    result = subprocess.run([sys.executable, "-c", _WRAPPER, *args], cwd=cwd, env=env,
                            capture_output=True, text=True, timeout=timeout)
    stdout, _, peak = result.stdout.rpartition("\nVmHWM ")
    result.stdout = stdout
    return result, int(peak) / 1024
