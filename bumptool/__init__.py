"""bumptool: preprocess assets for bump mapping and compare the classic techniques side by side."""

import pluggy

__version__ = "0.1.0"

hookimpl = pluggy.HookimplMarker("bumptool")

__all__ = ["__version__", "hookimpl"]
