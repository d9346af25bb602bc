"""Opening files in the viewer: what a dropped or chosen path is (scene, mesh or image, and which map), and the file dialog.

Pure Python apart from :class:`FileDialog`, which wraps imgui-bundle's portable-file-dialogs. On
Linux those dialogs are the desktop's own programs (zenity, matedialog, qarma or kdialog, looked
up on PATH at the first dialog); where none is installed there is no dialog to show, and the
viewer says so instead of offering a button that silently does nothing.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

from bumptool.preprocess.imageio import IMAGE_SUFFIXES
from bumptool.preprocess.meshio import MESH_SUFFIXES

#: The images the viewer opens as a map (its role from the name): every image bumptool reads but
#: OpenEXR, since the renderer reads diffuse and normal maps with Pillow
#: (:func:`bumptool.render.assets.load_colour`), which has no OpenEXR reader; only height maps
#: go through :func:`~bumptool.preprocess.imageio.read_height`, which has.
TEXTURE_SUFFIXES = tuple(suffix for suffix in IMAGE_SUFFIXES if suffix != ".exr")
SCENE_SUFFIXES = (".toml",)
DIALOG_PROGRAMS = ("zenity", "matedialog", "qarma", "kdialog")  # what portable-file-dialogs runs on Linux
_ROLE_WORDS = {
    "normal": ("normal", "nrm", "nor"),
    "height": ("height", "disp", "bump", "depth", "heightmap"),
}


def kind_of(path: str | Path) -> str:
    """``"scene"``, ``"mesh"``, ``"image"`` or ``"unknown"`` by the file's suffix."""
    suffix = Path(path).suffix.lower()
    if suffix in SCENE_SUFFIXES:
        return "scene"
    if suffix in MESH_SUFFIXES:
        return "mesh"
    if suffix in TEXTURE_SUFFIXES:
        return "image"
    return "unknown"


def texture_role(path: str | Path) -> str:
    """Which map an image file is, from the words in its name: normal, height, else diffuse."""
    words = Path(path).stem.lower().replace("-", "_").replace(".", "_").replace(" ", "_").split("_")
    for role, names in _ROLE_WORDS.items():
        if any(word in names for word in words):
            return role
    return "diffuse"


def dialog_program() -> str | None:
    """The dialog program portable-file-dialogs would run here, or None (Windows/macOS: their own API)."""
    if sys.platform in ("win32", "darwin"):
        return "native"
    for name in DIALOG_PROGRAMS:
        if shutil.which(name):
            return name
    return None


NO_DIALOG = (
    "no file dialog here: portable-file-dialogs runs zenity, matedialog, qarma or kdialog and none is "
    "installed; drop files on the window or type a path"
)


class FileDialog:
    """One open-file dialog in flight; :meth:`poll` returns the chosen paths once it is answered."""

    FILTERS = [
        "Scenes, meshes and images",
        " ".join(f"*{s}" for s in (*SCENE_SUFFIXES, *MESH_SUFFIXES, *TEXTURE_SUFFIXES)),
        "All files", "*",
    ]

    def __init__(self, folder: str | Path = "."):
        from imgui_bundle import portable_file_dialogs as pfd

        self._dialog = pfd.open_file("Open a scene, mesh or image", str(Path(folder).resolve()), self.FILTERS)

    def poll(self) -> list[str] | None:
        """None while the dialog is open; then the chosen paths (empty when cancelled)."""
        if not self._dialog.ready(0):
            return None
        return [p for p in self._dialog.result() if p]
