"""A plugin whose import fails."""

import bumptool_no_such_module  # noqa: F401  (line 3: the failure the host records)
