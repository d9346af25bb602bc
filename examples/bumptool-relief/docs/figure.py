"""Writes docs/relief.png: the relief technique beside parallax and the displaced geometry on the
tests' analytic field (60 degrees off the normal), and a bump under a grazing light without,
with hard and with soft self-shadows. Run from the distribution's folder:
``python docs/figure.py`` (bumptool and this plugin installed, or BUMPTOOL_PLUGIN_PATH set)."""

from __future__ import annotations

import math
import sys
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))

from relief_scenes import scene_file  # noqa: E402
from test_relief_technique import BUMP_DEPTH, bump, sines  # noqa: E402

from bumptool.testing import render_technique  # noqa: E402

SIZE = (224, 224)


def main() -> None:
    with tempfile.TemporaryDirectory() as folder:
        tmp = Path(folder)
        field = scene_file(tmp / "field", sines(), elevation=60.0)
        light = 100.0 * np.array([-math.cos(math.radians(15)), 0.0, math.sin(math.radians(15))])
        hill = scene_file(tmp / "bump", bump(), elevation=0.0, light=light, depth=BUMP_DEPTH, fov=12.0)
        panels = [
            ("displacement (geometry)", render_technique("displacement", scene=field, size=SIZE)),
            ("parallax", render_technique("parallax", scene=field, size=SIZE)),
            ("relief", render_technique("relief", scene=field, size=SIZE)),
            ("relief, no shadows", render_technique("relief", scene=hill, params={"self_shadow": False}, size=SIZE)),
            ("relief, hard shadows", render_technique("relief", scene=hill, params={"light_size": 0.0}, size=SIZE)),
            ("relief, light_size 8", render_technique("relief", scene=hill, params={"light_size": 8.0}, size=SIZE)),
        ]
    gap, band = 4, 18
    sheet = Image.new("RGB", (3 * SIZE[0] + 2 * gap, 2 * (SIZE[1] + band) + gap), (16, 16, 16))
    draw = ImageDraw.Draw(sheet)
    for index, (label, image) in enumerate(panels):
        x, y = (index % 3) * (SIZE[0] + gap), (index // 3) * (SIZE[1] + band + gap)
        draw.text((x + 4, y + 3), label, fill=(235, 235, 235))
        sheet.paste(Image.fromarray(image), (x, y + band))
    sheet.save(HERE / "relief.png")
    print(f"wrote {HERE / 'relief.png'}")


if __name__ == "__main__":
    main()
