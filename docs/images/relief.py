"""Makes relief.png: `bumptool render --technique all` on the default scene, face-on to the plane
(camera elevation 30: along the plane's normal) above and 60 degrees off its normal (elevation
89: from above) below, every technique following the default relief. The same as
`bumptool render --technique all --size 384x216 --columns 5 --camera 0,30,7` and `--camera 0,89,7`,
stacked. Run: python docs/images/relief.py"""

from pathlib import Path

import numpy as np

from bumptool.preprocess.pngwrite import write_png
from bumptool.render.commands import RenderRequest, render

VIEWS = ((0.0, 30.0, 7.0), (0.0, 89.0, 7.0))  # azimuth, elevation, distance (--camera)


def main() -> None:
    rows = [render(RenderRequest(technique="all", size=(384, 216), camera=view, columns=5)).image for view in VIEWS]
    gap = np.zeros((4, rows[0].shape[1], 3), np.uint8)
    write_png(Path(__file__).with_name("relief.png"), np.concatenate([rows[0], gap, rows[1]], axis=0))


if __name__ == "__main__":
    main()
