"""Measurements on rendered images shared by the GL test files (tests/test_render.py,
test_techniques.py, test_relief.py, test_tessellation.py), and the techniques bumptool ships."""

from __future__ import annotations

import numpy as np

REC709 = np.array([0.2126, 0.7152, 0.0722])  # luminance weights of (R, G, B)


def luminance(image: np.ndarray) -> np.ndarray:
    """(H, W) float64: the Rec. 709 luminance of an (H, W, 3) image, in its own levels (0-255)."""
    return image.astype(np.float64) @ REC709


def coverage(image: np.ndarray, background, threshold: float = 6.0) -> np.ndarray:
    """(H, W) bool: pixels whose largest channel differs from ``background`` (an RGB colour in
    [0, 1], e.g. ``scene.background``) by more than ``threshold`` levels."""
    target = np.round(np.asarray(background, np.float64) * 255.0)
    return np.abs(image.astype(np.float64) - target).max(axis=2) > threshold


def builtin_techniques() -> list[str]:
    """The techniques bumptool's own plugins register, in listing order, from the registry (an
    installed third-party technique, such as the example relief mapping, has its own tests)."""
    from bumptool.render.registry import HOST_DISTRIBUTION, default_registry

    registry = default_registry()
    return [name for name in registry.names()
            if (record := registry.plugin_for(name)) is not None and record.distribution == HOST_DISTRIBUTION]


def render_saved(renderer, scene, folder, name: str, size, camera=None, **options):
    """``renderer.render_image(scene, size, camera, **options)``, written to ``folder/name.png``
    to look at, every object drawn without error; returns (image, stats)."""
    from bumptool.preprocess.pngwrite import write_png

    image, stats = renderer.render_image(scene, size, camera, **options)
    write_png(folder / f"{name}.png", image)
    for entry in stats.objects:
        assert entry.error is None, entry.error
    return image, stats
