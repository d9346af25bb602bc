"""CPU-built mip chains (bumptool.render.mipmaps) against GL's own ``glGenerateMipmap`` on the
same context: every level of every format the renderer uploads, on even and odd sides."""

from __future__ import annotations

import ctypes

import numpy as np
import pytest

from bumptool.render import mipmaps
from bumptool.render.gpu import GL_SRGB8, GL_SRGB8_ALPHA8


@pytest.fixture(scope="module")
def ctx(egl_renderer):
    return egl_renderer.ctx


def gl_levels(ctx, image: np.ndarray, dtype: str, internal: int | None) -> list[np.ndarray]:
    h, w = image.shape[:2]
    components = 1 if image.ndim == 2 else image.shape[2]
    extra = {"internal_format": internal} if internal else {}
    texture = ctx.texture((w, h), components, np.ascontiguousarray(image).tobytes(), dtype=dtype, alignment=1, **extra)
    texture.build_mipmaps()
    levels, level = [], 1
    while (w, h) != (1, 1):
        w, h = max(1, w // 2), max(1, h // 2)
        raw = texture.read(level=level, alignment=1)
        levels.append(np.frombuffer(raw, image.dtype).reshape((h, w, components) if image.ndim == 3 else (h, w)))
        level += 1
    texture.release()
    return levels


def cpu_levels(ctx, image: np.ndarray, dtype: str, internal: int | None) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """(mip_chain's levels, the same levels read back after mipmaps.upload)."""
    h, w = image.shape[:2]
    components = 1 if image.ndim == 2 else image.shape[2]
    extra = {"internal_format": internal} if internal else {}
    texture = ctx.texture((w, h), components, np.ascontiguousarray(image).tobytes(), dtype=dtype, alignment=1, **extra)
    chain = mipmaps.mip_chain(image, srgb=internal is not None)
    gl = mipmaps.gl_functions(ctx)
    assert gl is not None, "this moderngl does not expose its GL loader"
    mipmaps.upload(gl, ctx, texture, chain, internal)
    back = [read_level(ctx, texture, level, expected) for level, expected in enumerate(chain, 1)]
    texture.release()
    return chain, back


def read_level(ctx, texture, level: int, like: np.ndarray) -> np.ndarray:
    """Level ``level`` of ``texture`` with glGetTexImage (moderngl reads only the levels its own
    build_mipmaps made)."""
    load = ctx.mglo._context.load_opengl_function
    get = ctypes.CFUNCTYPE(None, ctypes.c_uint, ctypes.c_int, ctypes.c_uint, ctypes.c_uint, ctypes.c_void_p)(
        load("glGetTexImage"))
    pack = ctypes.CFUNCTYPE(None, ctypes.c_uint, ctypes.c_int)(load("glPixelStorei"))
    out = np.empty_like(like)
    mipmaps.bind(mipmaps.gl_functions(ctx), ctx, texture)
    pack(0x0D05, 1)  # GL_PACK_ALIGNMENT
    components = 1 if like.ndim == 2 else like.shape[2]
    get(mipmaps.GL_TEXTURE_2D, level, mipmaps.PIXEL_FORMATS[components],
        mipmaps.GL_UNSIGNED_BYTE if like.dtype == np.uint8 else mipmaps.GL_FLOAT, out.ctypes.data)
    return out


CASES = [  # (name, shape, dtype, internal format)
    ("rgb8", (64, 64, 3), "f1", None),
    ("rgb8-odd", (45, 27, 3), "f1", None),
    ("rgba8", (32, 16, 4), "f1", None),
    ("rg8", (16, 64, 2), "f1", None),
    ("r8-row", (1, 64), "f1", None),
    ("rgb8-strips", (600, 8, 3), "f1", None),  # level 1 made in more than one strip
    ("srgb8", (64, 32, 3), "f1", GL_SRGB8),
    ("srgb8-alpha", (33, 64, 4), "f1", GL_SRGB8_ALPHA8),
    ("srgb8-alpha-even", (32, 64, 4), "f1", GL_SRGB8_ALPHA8),
    ("srgb8-strips", (520, 6, 3), "f1", GL_SRGB8),
    ("r32f", (64, 64), "f4", None),
    ("r32f-odd", (37, 50), "f4", None),
    ("rgb32f", (16, 48, 3), "f4", None),
]


def box_means(image: np.ndarray, level: int, srgb: bool) -> np.ndarray | None:
    """Ground truth for level ``level`` of an image whose sides are powers of two: the mean of each
    2^level x 2^level block, in linear light for sRGB colour (encoded again); None otherwise."""
    h, w = image.shape[:2]
    k = 2 ** level
    if h & (h - 1) or w & (w - 1) or k > min(h, w):
        return None
    values = image.astype(np.float64)
    if image.dtype == np.uint8:
        values = values / 255
        if srgb:
            c = values[..., :3]
            values[..., :3] = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    blocks = values.reshape(h // k, k, w // k, k, *values.shape[2:]).mean(axis=(1, 3))
    if image.dtype == np.uint8:
        if srgb:
            c = blocks[..., :3]
            blocks[..., :3] = np.where(c <= 0.0031308, c * 12.92, 1.055 * c ** (1 / 2.4) - 0.055)
        blocks = blocks * 255
    return blocks


@pytest.mark.parametrize("name, shape, dtype, internal", CASES, ids=[c[0] for c in CASES])
def test_cpu_levels_match_gl_generate_mipmap_and_the_box_means(ctx, name, shape, dtype, internal):
    rng = np.random.default_rng(len(name))
    noise = rng.random(shape).astype(np.float32)
    if dtype == "f1":
        image = (noise * 255).round().astype(np.uint8)
    else:
        image = (noise * 4 - 1).astype(np.float32)  # heights: any sign, beyond [0, 1]
    reference = gl_levels(ctx, image, dtype, internal)
    chain, back = cpu_levels(ctx, image, dtype, internal)
    assert [level.shape for level in chain] == [level.shape for level in reference]  # down to 1x1
    for number, (ours, uploaded, theirs) in enumerate(zip(chain, back, reference), 1):
        assert np.array_equal(uploaded, ours), number  # upload() put each level where GL samples it
        truth = box_means(image, number, internal is not None)
        difference = np.abs(ours.astype(np.float64) - theirs.astype(np.float64))
        if dtype == "f1":
            if truth is not None:  # one rounding: the nearest 8-bit value to the exact mean
                assert np.abs(ours - truth).max() <= 0.5 + 1e-3, number
            # llvmpipe rounds every level up by up to half a step, so its levels drift up (about
            # a step by the third level); never more than two steps from ours
            assert difference.max() <= 1 + number // 2, (number, difference.max())
        else:
            if truth is not None:
                assert np.abs(ours - truth).max() < 1e-5, number
            assert difference.max() < 1e-4, (number, difference.max())
    assert ctx.error == "GL_NO_ERROR"


def test_the_renderer_uses_cpu_chains_on_software_gl_and_renders_alike(egl_renderer, tmp_path):
    """The default scene from far away (its maps minified to deep levels), with the renderer's CPU
    chains and with GL's. llvmpipe's levels drift up by half a step a level (up to 5 steps at the
    deepest, which tilts its normal maps), ours do not: the images agree broadly, not exactly."""
    from gl_images import render_saved

    from bumptool.render.camera import OrbitCamera
    from bumptool.render.scene import default_scene

    scene = default_scene()
    far = OrbitCamera(target=(0.0, 0.0, 0.0), azimuth=30.0, elevation=12.0, distance=14.0, fov=35.0)
    from bumptool.render.renderer import is_software

    resources = egl_renderer.resources
    if not is_software(egl_renderer.gl_renderer):
        pytest.skip(f"{egl_renderer.gl_renderer}: a GPU keeps glGenerateMipmap")
    assert resources._mip_gl is not None  # software GL: CPU chains in use
    cpu, _ = render_saved(egl_renderer, scene, tmp_path, "cpu", (160, 96), far, technique="normal")
    saved = resources._mip_gl
    resources.release()
    resources._mip_gl = None  # GL's glGenerateMipmap from here
    try:
        gl, _ = render_saved(egl_renderer, scene, tmp_path, "gl", (160, 96), far, technique="normal")
    finally:
        resources.release()
        resources._mip_gl = saved
    objects = (cpu != cpu[0, 0]).any(axis=2) | (gl != gl[0, 0]).any(axis=2)
    assert 500 < objects.sum() < 5000  # the three objects, small
    difference = np.abs(cpu.astype(np.int16) - gl.astype(np.int16)).max(axis=2)[objects]
    assert np.median(difference) <= 8 and difference.mean() < 12, (np.median(difference), difference.mean())
