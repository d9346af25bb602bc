"""The interactive viewer (`bumptool view`): a glfw window, Dear ImGui panels, the shared renderer.

:mod:`bumptool.viewer.app` is the viewer (``Viewer``, ``ViewerOptions``, ``run_viewer``) and
:mod:`bumptool.viewer.window` its glfw window; this package imports neither, so the CLI can read
:mod:`bumptool.viewer.keys` for its help without loading the viewer.
"""
