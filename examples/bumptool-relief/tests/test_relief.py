"""Tests for the relief technique: pytest, with a headless OpenGL context (EGL; Mesa llvmpipe will do)."""

import numpy as np

from bumptool.testing import render_technique


def test_relief_renders_the_default_scene(bumptool_context):  # the fixture fails the test on a GL error
    image = render_technique('relief', size=(96, 64), ctx=bumptool_context)
    assert image.shape == (64, 96, 3) and image.dtype == np.uint8
    background = image[0, 0].astype(int)
    drawn = np.any(np.abs(image.astype(int) - background) > 8, axis=2)
    assert drawn.mean() > 0.05  # the plane, sphere and teapot were drawn


def test_relief_height_scale_changes_the_picture():
    low = render_technique('relief', params={'height_scale': 0.0}, size=(96, 64))
    high = render_technique('relief', params={'height_scale': 0.5}, size=(96, 64))
    assert np.abs(low.astype(int) - high.astype(int)).max() > 8
