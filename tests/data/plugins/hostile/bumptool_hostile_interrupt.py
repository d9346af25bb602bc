"""Raises KeyboardInterrupt at import (no user pressed Ctrl-C)."""

raise KeyboardInterrupt
