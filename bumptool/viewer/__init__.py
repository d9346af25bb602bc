"""The interactive viewer (`bumptool view`): a glfw window, Dear ImGui panels, the shared renderer."""

from bumptool.viewer.app import Viewer, ViewerOptions, run_viewer

__all__ = ["Viewer", "ViewerOptions", "run_viewer"]
