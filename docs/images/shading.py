"""Makes shading.png: every technique on the default scene under the report's Blinn-Phong (top)
and under glTF metallic-roughness PBR (bottom; the built-in objects are dielectrics of roughness
0.5), then a row of spheres under PBR, metallic 0 and 1 at roughness 0.9, 0.6, 0.35 and 0.15
(the GGX highlight narrows and brightens as roughness drops). The first two rows are
`bumptool render --technique all --size 320x180 --columns 5 [--shading pbr]`.
Run: python docs/images/shading.py"""

from pathlib import Path

import numpy as np

from bumptool.preprocess.pngwrite import write_png
from bumptool.render import headless
from bumptool.render.camera import OrbitCamera
from bumptool.render.commands import RenderRequest, render
from bumptool.render.renderer import Renderer
from bumptool.render.scene import Light, Scene, SceneObject, Transform

ROUGHNESS = (0.9, 0.6, 0.35, 0.15)


def spheres(width: int) -> np.ndarray:
    objects = []
    for row, metallic in enumerate((0.0, 1.0)):
        for column, roughness in enumerate(ROUGHNESS):
            objects.append(SceneObject(
                name=f"m{metallic:g}-r{roughness:g}", mesh="sphere", texture_set=None,
                textures={"diffuse": np.full((4, 4, 3), 255, np.uint8)}, technique="basic", shading="pbr",
                base_color_factor=(0.95, 0.64, 0.54, 1.0) if metallic else (0.6, 0.1, 0.1, 1.0),
                metallic_factor=metallic, roughness_factor=roughness,
                transform=Transform(position=(2.6 * column - 3.9, 1.15 - 2.3 * row, 0.0)),
            ))
    scene = Scene(objects=objects, lights=[Light(position=(-4.0, 5.0, 8.0), intensity=1.6, attenuation=(1.0, 0.0, 0.0)),
                                            Light(position=(6.0, -1.0, 5.0), intensity=0.5, attenuation=(1.0, 0.0, 0.0))],
                  background=(0.08, 0.09, 0.11))
    ctx = headless.create_context()
    renderer = Renderer(ctx)
    try:
        height = width * 34 // 100
        image, _ = renderer.render_image(scene, (width, height), OrbitCamera(distance=8.0, elevation=0.0, fov=35.0))
    finally:
        renderer.release()
        ctx.release()
    return image


def main() -> None:
    rows = [render(RenderRequest(technique="all", size=(320, 180), columns=5, shading=shading)).image
            for shading in ("blinn_phong", "pbr")]
    width = rows[0].shape[1]
    rows.append(spheres(width))
    gap = np.zeros((4, width, 3), np.uint8)
    write_png(Path(__file__).with_name("shading.png"), np.concatenate([rows[0], gap, rows[1], gap, rows[2]], axis=0))


if __name__ == "__main__":
    main()
