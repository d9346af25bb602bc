"""Height -> normal baking: definition, every option, analytic accuracy, and the PNG writer/reader."""

from __future__ import annotations

import io
import os
import struct
import zlib
from pathlib import Path

import numpy as np
import png  # pypng: an independent (pure Python) PNG decoder, used to check 16-bit output
import pytest
from cli_contract import run_bumptool
from PIL import Image

from bumptool.errors import InputError, OutputError
from bumptool.preprocess import imageio, normalmap, pngwrite
from bumptool.preprocess.normalmap import (
    decode_normal,
    encode_normal,
    height_gradient,
    height_to_normal,
)

FILTERS = ["central", "sobel", "scharr", "prewitt"]


# ----------------------------------------------------------------------------------- helpers


def sine_field(size: int, period: int, amplitude: float):
    """Tileable h = 0.5 + A sin(w x) sin(w y), y up the image (y = -row), and its exact slopes."""
    index = np.arange(size, dtype=np.float64)
    x = index[None, :]
    y = -index[:, None]
    w = 2.0 * np.pi / period
    h = 0.5 + amplitude * np.sin(w * x) * np.sin(w * y)
    dhdx = amplitude * w * np.cos(w * x) * np.sin(w * y)
    dhdy = amplitude * w * np.sin(w * x) * np.cos(w * y)
    return h, dhdx, dhdy


def analytic_normal(dhdx, dhdy, strength):
    n = np.stack([-strength * dhdx, -strength * dhdy, np.ones_like(dhdx)], axis=-1)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def angles_deg(a, b):
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    return np.degrees(np.arccos(np.clip((a * b).sum(-1), -1.0, 1.0)))


def read_png_pypng(path_or_bytes) -> tuple[np.ndarray, dict]:
    """Decode with pypng (not Pillow); returns (H, W, C) uint8/uint16 and pypng's info."""
    reader = png.Reader(bytes=path_or_bytes) if isinstance(path_or_bytes, bytes) else png.Reader(
        filename=str(path_or_bytes)
    )
    width, height, rows, info = reader.read()
    dtype = np.uint16 if info["bitdepth"] > 8 else np.uint8
    data = np.array([np.asarray(row, dtype=dtype) for row in rows]).reshape(height, width, -1)
    return data, info


def save_float_tiff(path: Path, h: np.ndarray) -> Path:
    Image.fromarray(np.asarray(h, dtype=np.float32)).save(path)
    return path


def ramp_x(rows=6, cols=9, slope=0.05):
    return np.tile(np.arange(cols, dtype=np.float32) * np.float32(slope), (rows, 1))


def ramp_y(rows=9, cols=6, slope=0.05):
    # Height grows UP the image (towards row 0): dh/dy = +slope.
    return np.tile((rows - 1 - np.arange(rows, dtype=np.float32))[:, None] * np.float32(slope), (1, cols))


# ---------------------------------------------------------------------------------- accuracy


@pytest.mark.parametrize(
    ("period", "strength", "bound16"),
    [
        (64, 16.0, 0.05),  # normals tilted up to 35 degrees (mean 25)
        (32, 1.0, 0.05),   # the shortest period allowed, gentle slopes (up to 5 degrees)
    ],
)
def test_sine_accuracy_through_written_png(tmp_path, period, strength, bound16):
    """Mean angular error against the analytic normal, decoded from the PNG files bake writes.

    The central difference of a sampled sine is sin(w)/w times the true slope (w = 2 pi / P).
    That bias alone gives ~0.035 deg at P = 64 for these slopes, and stays under 0.046 deg at
    P >= 64 for any strength; at P = 32 it reaches 0.17 deg on steep slopes (no 3-tap filter
    meets 0.05 deg there), hence the gentle strength for the P = 32 case.
    """
    size = 256
    h, dhdx, dhdy = sine_field(size, period, 0.45)
    source = save_float_tiff(tmp_path / "sine.tif", h)
    truth = analytic_normal(dhdx, dhdy, strength)

    out8 = tmp_path / "n8.png"
    report = normalmap.bake_normal_file(source, out8, strength=strength, bits=8)
    assert (report["width"], report["height"], report["bits"]) == (size, size, 8)
    with Image.open(out8) as image:
        assert image.mode == "RGB"
        rgb8 = np.asarray(image)
    error8 = angles_deg(decode_normal(rgb8), truth).mean()

    out16 = tmp_path / "n16.png"
    normalmap.bake_normal_file(source, out16, strength=strength, bits=16)
    rgb16, info = read_png_pypng(out16)
    assert info["bitdepth"] == 16 and rgb16.shape == (size, size, 3)
    error16 = angles_deg(decode_normal(rgb16), truth).mean()

    print(f"\nsine P={period} S={strength}: mean angular error 8-bit {error8:.4f} deg, "
          f"16-bit {error16:.4f} deg")
    assert error8 <= 0.5
    assert error16 <= bound16
    # 8-bit quantisation dominates its error; the 16-bit file is as good as the float normals.
    float_error = angles_deg(height_to_normal(h.astype(np.float32), strength), truth).mean()
    assert abs(error16 - float_error) < 0.002
    assert error8 > 4 * error16


def test_central_difference_of_sine_is_the_sinc_scaled_slope():
    period, amplitude = 32, 0.45
    h, dhdx, dhdy = sine_field(128, period, amplitude)
    gx, gy = height_gradient(h.astype(np.float32), "central")
    w = 2 * np.pi / period
    shrink = np.sin(w) / w  # 0.9936 for P = 32
    np.testing.assert_allclose(gx, dhdx * shrink, atol=2e-7)
    np.testing.assert_allclose(gy, dhdy * shrink, atol=2e-7)


# ------------------------------------------------------------------------- definition/options


def test_flat_height_gives_straight_up_normals_and_codes():
    n = height_to_normal(np.full((5, 7), 0.3, np.float32))
    assert n.shape == (5, 7, 3) and n.dtype == np.float32
    np.testing.assert_array_equal(n.reshape(-1, 3), np.tile([0.0, 0.0, 1.0], (35, 1)))
    assert encode_normal(n)[0, 0].tolist() == [128, 128, 255]
    assert encode_normal(n, bits=16)[0, 0].tolist() == [32768, 32768, 65535]


@pytest.mark.parametrize("filter", FILTERS)
def test_every_filter_gives_the_same_slope_on_a_ramp(filter):
    slope = 0.05
    gx, gy = height_gradient(ramp_x(slope=slope), filter, wrap=False)
    np.testing.assert_allclose(gx[:, 1:-1], slope, rtol=1e-5)
    np.testing.assert_allclose(gy, 0.0, atol=1e-7)
    gx, gy = height_gradient(ramp_y(slope=slope), filter, wrap=False)
    np.testing.assert_allclose(gy[1:-1, :], slope, rtol=1e-5)  # y is UP: height rises to row 0
    np.testing.assert_allclose(gx, 0.0, atol=1e-7)
    # and the normal leans away from the rise: n = normalize(-S*c, 0, 1)
    n = height_to_normal(ramp_x(slope=slope), strength=3.0, filter=filter, wrap=False)
    expected = np.array([-3 * slope, 0.0, 1.0]) / np.hypot(3 * slope, 1.0)
    np.testing.assert_allclose(n[:, 1:-1].reshape(-1, 3), np.tile(expected, (6 * 7, 1)), atol=1e-6)


def test_filters_differ_off_the_ramp():
    """The smoothing across the derivative matters on a non-planar field (so filters are real)."""
    rng = np.random.default_rng(3)
    h = rng.random((32, 32)).astype(np.float32)
    results = [height_gradient(h, name)[0] for name in FILTERS]
    for i in range(len(FILTERS)):
        for j in range(i + 1, len(FILTERS)):
            assert np.abs(results[i] - results[j]).max() > 1e-3


@pytest.mark.parametrize("strength", [0.0, 0.5, 2.0, 7.0, -1.5])
def test_strength_scales_the_slope(strength):
    h, _, _ = sine_field(64, 32, 0.4)
    h = h.astype(np.float32)
    gx, gy = height_gradient(h)
    n = height_to_normal(h, strength=strength)
    np.testing.assert_allclose(n[..., 0] / n[..., 2], -strength * gx, atol=1e-5)
    np.testing.assert_allclose(n[..., 1] / n[..., 2], -strength * gy, atol=1e-5)
    np.testing.assert_allclose(np.linalg.norm(n, axis=-1), 1.0, atol=1e-6)


def test_wrap_and_clamp_at_the_edges():
    slope, cols = 0.05, 9
    h = ramp_x(cols=cols, slope=slope)
    wrapped, _ = height_gradient(h, wrap=True)
    clamped, _ = height_gradient(h, wrap=False)
    # interior identical
    np.testing.assert_allclose(wrapped[:, 1:-1], clamped[:, 1:-1])
    # wrap: column 0 sees the last column on its left, the last column sees column 0 on its right
    np.testing.assert_allclose(wrapped[:, 0], (h[:, 1] - h[:, -1]) / 2, rtol=1e-6)
    np.testing.assert_allclose(wrapped[:, -1], (h[:, 0] - h[:, -2]) / 2, rtol=1e-6)
    assert wrapped[0, 0] == pytest.approx(-slope * (cols - 2) / 2, rel=1e-5)
    # clamp: the edge texel repeats, which halves the one-sided slope
    np.testing.assert_allclose(clamped[:, 0], slope / 2, rtol=1e-5)
    np.testing.assert_allclose(clamped[:, -1], slope / 2, rtol=1e-5)
    # and the same along y (top/bottom rows)
    hy = ramp_y(slope=slope)
    _, wy = height_gradient(hy, wrap=True)
    _, cy = height_gradient(hy, wrap=False)
    np.testing.assert_allclose(wy[0], (hy[-1] - hy[1]) / 2, rtol=1e-6)
    np.testing.assert_allclose(cy[0], slope / 2, rtol=1e-5)
    np.testing.assert_allclose(cy[-1], slope / 2, rtol=1e-5)


def test_wrap_makes_a_tileable_map_seamless():
    h, dhdx, dhdy = sine_field(96, 32, 0.45)
    n = height_to_normal(h.astype(np.float32), strength=4.0, filter="sobel", wrap=True)
    # Shifting the tile shifts the normals: no seam at the old edges.
    n_shifted = height_to_normal(np.roll(h, (17, 41), (0, 1)).astype(np.float32), 4.0, "sobel")
    np.testing.assert_allclose(np.roll(n, (17, 41), (0, 1)), n_shifted, atol=1e-6)
    edge = angles_deg(n[:, [0, -1]], analytic_normal(dhdx, dhdy, 4.0)[:, [0, -1]]).max()
    clamped = height_to_normal(h.astype(np.float32), 4.0, "sobel", wrap=False)
    edge_clamped = angles_deg(clamped[:, [0, -1]], analytic_normal(dhdx, dhdy, 4.0)[:, [0, -1]]).max()
    assert edge < 1.0 < edge_clamped


def test_directx_flips_green_only():
    h, _, _ = sine_field(64, 32, 0.45)
    n = height_to_normal(h.astype(np.float32), strength=5.0)
    for bits in (8, 16):
        gl = encode_normal(n, bits, "opengl")
        dx = encode_normal(n, bits, "directx")
        np.testing.assert_array_equal(gl[..., [0, 2]], dx[..., [0, 2]])
        flipped = n * np.array([1, -1, 1], np.float32)
        np.testing.assert_array_equal(dx, encode_normal(flipped, bits, "opengl"))
        assert (gl[..., 1] != dx[..., 1]).mean() > 0.5
        # decoding undoes the flip up to one code (0 has no exact code: 0.5 * 255 = 127.5)
        step = 2.0 / (2**bits - 1)
        np.testing.assert_allclose(decode_normal(dx, "directx"), decode_normal(gl), atol=1.01 * step)


def test_invert_negates_the_slopes():
    h, _, _ = sine_field(64, 32, 0.45)
    h = (h * 0.7 + 0.1).astype(np.float32)
    n = height_to_normal(h, strength=3.0)
    m = height_to_normal(h, strength=3.0, invert=True)
    np.testing.assert_allclose(m[..., :2], -n[..., :2], atol=1e-6)
    np.testing.assert_allclose(m[..., 2], n[..., 2], atol=1e-6)
    np.testing.assert_allclose(height_to_normal(1 - h, 3.0), m, atol=1e-6)


def test_encode_rounds_to_the_nearest_code():
    rng = np.random.default_rng(5)
    v = rng.normal(size=(1000, 3)).astype(np.float32)
    v /= np.linalg.norm(v, axis=-1, keepdims=True)
    # float32 arithmetic: within 0.001 of a code at 8 bits, 0.01 of a code at 16 bits
    for bits, top, slack in ((8, 255, 1e-3), (16, 65535, 1e-2)):
        codes = encode_normal(v, bits)
        assert codes.dtype == (np.uint8 if bits == 8 else np.uint16)
        exact = (v.astype(np.float64) * 0.5 + 0.5) * top
        assert np.abs(codes - exact).max() <= 0.5 + slack
        assert (np.abs(codes - exact) > 0.5).mean() < 0.01
        extremes = encode_normal(np.array([[1, -1, 0]], np.float32), bits)
        assert extremes.tolist() == [[top, 0, (top + 1) // 2]]
        back = decode_normal(codes, normalize=False)
        assert np.abs(back - v).max() <= 1.0 / top + 1e-6


def test_blur_removes_high_frequency_slope_and_keeps_the_low():
    size = 128
    low, _, _ = sine_field(size, 64, 0.3)
    index = np.arange(size)
    ripple = 0.02 * np.sin(np.pi * index / 2)[None, :] * np.cos(np.pi * index / 2)[:, None]  # period 4
    noise = 0.01 * np.random.default_rng(0).standard_normal((size, size))
    h = (low + ripple + noise).astype(np.float32)
    gx_low, _ = height_gradient(low.astype(np.float32), "sobel")

    def split(normals):
        """Slope dh/dx from the normals, as (gain on the low sine, rms of everything else)."""
        slope = -normals[..., 0] / normals[..., 2] / 4.0
        gain = float((slope * gx_low).sum() / (gx_low * gx_low).sum())
        return gain, float(np.std(slope - gain * gx_low))

    gain_sharp, rest_sharp = split(height_to_normal(h, strength=4.0, filter="sobel"))
    gain_soft, rest_soft = split(height_to_normal(h, strength=4.0, filter="sobel", blur=2.0))
    print(f"\nblur 2: low-sine gain {gain_sharp:.3f} -> {gain_soft:.3f}, "
          f"high-frequency rms slope {rest_sharp:.5f} -> {rest_soft:.5f}")
    assert rest_soft < 0.1 * rest_sharp
    assert gain_sharp == pytest.approx(1.0, abs=0.01)
    # Gaussian gain exp(-2 pi^2 sigma^2 |k|^2): period 64 along x and y, sigma 2 -> 0.962
    assert gain_soft == pytest.approx(np.exp(-2 * np.pi**2 * 4 * 2 / 64**2), abs=0.005)


def test_blur_wraps_when_tiling_and_clamps_otherwise():
    rng = np.random.default_rng(1)
    h = rng.random((40, 56)).astype(np.float32)
    shift = (11, 23)
    tiled = height_to_normal(h, blur=3.0, wrap=True)
    tiled_shifted = height_to_normal(np.roll(h, shift, (0, 1)), blur=3.0, wrap=True)
    np.testing.assert_allclose(np.roll(tiled, shift, (0, 1)), tiled_shifted, atol=1e-5)
    clamped = height_to_normal(h, blur=3.0, wrap=False)
    clamped_shifted = height_to_normal(np.roll(h, shift, (0, 1)), blur=3.0, wrap=False)
    assert np.abs(np.roll(clamped, shift, (0, 1)) - clamped_shifted).max() > 1e-3


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="unknown filter"):
        height_to_normal(np.zeros((4, 4), np.float32), filter="laplace")
    with pytest.raises(ValueError, match="bits"):
        encode_normal(np.zeros((2, 2, 3), np.float32), bits=12)
    with pytest.raises(ValueError, match="convention"):
        encode_normal(np.zeros((2, 2, 3), np.float32), convention="vulkan")
    with pytest.raises(ValueError, match=r"\(H, W\)"):
        height_to_normal(np.zeros((4, 4, 3), np.float32))


def test_tiny_images():
    for shape in [(1, 1), (1, 5), (5, 1), (2, 2)]:
        h = np.random.default_rng(0).random(shape).astype(np.float32)
        for wrap in (True, False):
            for name in FILTERS:
                n = height_to_normal(h, 2.0, name, wrap)
                assert n.shape == shape + (3,)
                assert np.isfinite(n).all()
                np.testing.assert_allclose(np.linalg.norm(n, axis=-1), 1.0, atol=1e-6)


# --------------------------------------------------------------------------- bake_normal_file


@pytest.mark.parametrize(
    "options",
    [
        {},
        {"filter": "sobel", "wrap": False, "convention": "directx", "bits": 16},
        {"filter": "scharr", "invert": True, "blur": 1.5, "strength": 3.0},
        {"filter": "prewitt", "bits": 16, "strength": -2.0, "wrap": False, "blur": 0.7},
    ],
)
def test_bake_file_equals_the_library_functions(tmp_path, options):
    """The streamed, banded, threaded bake writes exactly encode_normal(height_to_normal(h))."""
    rng = np.random.default_rng(7)
    h16 = (rng.random((301, 517)) * 65535).astype(np.uint16)  # odd size: several bands
    source = tmp_path / "h16.png"
    Image.fromarray(h16).save(source)
    height, notes = imageio.read_height(source)
    assert notes == []
    np.testing.assert_array_equal(height, h16.astype(np.float32) / np.float32(65535))
    options = dict(options)
    bits = options.pop("bits", 8)
    convention = options.pop("convention", "opengl")
    expected = encode_normal(height_to_normal(height, **options), bits, convention)
    out = tmp_path / "n.png"
    for threads in (1, 2):
        report = normalmap.bake_normal_file(
            source, out, bits=bits, convention=convention, force=True, threads=threads, **options
        )
        assert report["bits"] == bits and report["bytes"] == out.stat().st_size
        written, info = read_png_pypng(out)
        assert info["bitdepth"] == bits and not info["alpha"] and not info["greyscale"]
        np.testing.assert_array_equal(written, expected)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["h16.png", "n.png"]


def test_force_and_overwrite_rules(tmp_path):
    source = tmp_path / "h.png"
    Image.fromarray((np.random.default_rng(2).random((16, 16)) * 255).astype(np.uint8)).save(source)
    out = tmp_path / "n.png"
    out.write_bytes(b"keep me")
    with pytest.raises(OutputError, match="already exists"):
        normalmap.bake_normal_file(source, out)
    assert out.read_bytes() == b"keep me"
    with pytest.raises(OutputError, match="is the input"):
        normalmap.bake_normal_file(source, source, force=True)
    with pytest.raises(OutputError, match="output folder .*missing does not exist"):
        normalmap.bake_normal_file(source, tmp_path / "missing" / "n.png")
    report = normalmap.bake_normal_file(source, out, force=True)
    assert (report["width"], report["height"], report["bits"]) == (16, 16, 8)
    with Image.open(out) as image:
        assert image.size == (16, 16) and image.mode == "RGB"
    mask = os.umask(0)
    os.umask(mask)
    assert out.stat().st_mode & 0o777 == 0o666 & ~mask
    assert sorted(p.name for p in tmp_path.iterdir()) == ["h.png", "n.png"]


# ----------------------------------------------------------------------------- reading heights


def test_rgb_input_is_converted_with_a_notice(tmp_path):
    rng = np.random.default_rng(4)
    rgb = (rng.random((20, 30, 3)) * 255).astype(np.uint8)
    Image.fromarray(rgb).save(tmp_path / "rgb.png")
    messages = []
    normalmap.bake_normal_file(tmp_path / "rgb.png", tmp_path / "n.png", notice=messages.append)
    assert len(messages) == 1 and "converted RGB to luminance" in messages[0]
    height, notes = imageio.read_height(tmp_path / "rgb.png")
    luma = (rgb.astype(np.float64) @ np.array(imageio.LUMA_WEIGHTS)) / 255
    np.testing.assert_allclose(height, luma, atol=1e-6)
    assert notes == messages

    rgba = np.dstack([rgb, np.full((20, 30), 7, np.uint8)])
    Image.fromarray(rgba).save(tmp_path / "rgba.png")
    height_a, notes_a = imageio.read_height(tmp_path / "rgba.png")
    np.testing.assert_array_equal(height_a, height)
    assert "RGBA" in notes_a[0] and "alpha ignored" in notes_a[0]

    gray = np.repeat(rgb[..., :1], 3, axis=2)
    Image.fromarray(gray).save(tmp_path / "gray_rgb.png")
    height_g, notes_g = imageio.read_height(tmp_path / "gray_rgb.png")
    np.testing.assert_array_equal(height_g, rgb[..., 0].astype(np.float32) / np.float32(255))
    assert "exact" in notes_g[0]


def test_grayscale_inputs_are_read_exactly(tmp_path):
    rng = np.random.default_rng(6)
    g8 = (rng.random((9, 11)) * 255).astype(np.uint8)
    Image.fromarray(g8).save(tmp_path / "g8.png")
    h8, notes8 = imageio.read_height(tmp_path / "g8.png")
    assert h8.dtype == np.float32 and h8.shape == (9, 11) and notes8 == []
    np.testing.assert_allclose(h8, g8 / 255.0, atol=1e-7)
    g16 = (rng.random((9, 11)) * 65535).astype(np.uint16)
    g16[0, 0], g16[0, 1] = 0, 65535
    (tmp_path / "g16.png").write_bytes(pngwrite.encode_png(g16))  # our own 16-bit gray writer
    h16, notes16 = imageio.read_height(tmp_path / "g16.png")
    assert notes16 == [] and h16[0, 0] == 0.0 and h16[0, 1] == 1.0
    np.testing.assert_allclose(h16, g16 / 65535.0, atol=1e-7)


def test_float_tiff_heights(tmp_path):
    f = np.linspace(0, 1, 48, dtype=np.float32).reshape(6, 8)
    h, notes = imageio.read_height(save_float_tiff(tmp_path / "f.tif", f))
    np.testing.assert_array_equal(h, f)
    assert notes == []
    metres = f * 250.0 - 20.0
    h2, notes2 = imageio.read_height(save_float_tiff(tmp_path / "m.tif", metres))
    np.testing.assert_allclose(h2, f, atol=1e-6)
    assert "rescaled to [0, 1]" in notes2[0] and "-20" in notes2[0] and "230" in notes2[0]
    bad = f.copy()
    bad[2, 5] = np.inf
    with pytest.raises(InputError, match=r"1 infinite value\(s\) \(first at row 2, column 5\)"):
        imageio.read_height(save_float_tiff(tmp_path / "bad.tif", bad))


def test_tiffs_beyond_pillow_are_read_with_tifffile(tmp_path):
    tifffile = pytest.importorskip("tifffile")
    rng = np.random.default_rng(10)
    f64 = rng.random((12, 10))
    tifffile.imwrite(tmp_path / "f64.tif", f64)
    h, notes = imageio.read_height(tmp_path / "f64.tif")
    assert notes == []
    np.testing.assert_array_equal(h, f64.astype(np.float32))
    rgb16 = (rng.random((12, 10, 3)) * 65535).astype(np.uint16)
    tifffile.imwrite(tmp_path / "rgb16.tif", rgb16)
    h, notes = imageio.read_height(tmp_path / "rgb16.tif")
    luma = (rgb16.astype(np.float64) @ np.array(imageio.LUMA_WEIGHTS)) / 65535
    np.testing.assert_allclose(h, luma, atol=1e-6)  # all 16 bits kept (8 bits would be 2e-3 off)
    assert notes == ["converted RGB TIFF to luminance (Rec. 709 weights)"]


# ---------------------------------------------------------------------------------- PNG writer


@pytest.mark.parametrize(
    ("shape", "dtype"),
    [((5, 7), np.uint8), ((33, 17, 3), np.uint8), ((40, 21, 4), np.uint8), ((1, 1, 3), np.uint8),
     ((19, 23), np.uint16), ((37, 29, 3), np.uint16), ((13, 8, 4), np.uint16), ((1, 1, 4), np.uint16)],
)
@pytest.mark.parametrize("compressor", ["zlib", "isal"])
def test_png_round_trip(shape, dtype, compressor):
    if compressor == "isal":
        pytest.importorskip("isal")
    rng = np.random.default_rng(sum(shape))
    array = rng.integers(0, np.iinfo(dtype).max + 1, size=shape, dtype=dtype)
    array[: shape[0] // 2] //= 16  # some smooth, compressible rows too
    # many bands: exercises the stitching of separately deflated pieces
    data = pngwrite.encode_png(array, band_bytes=100, compressor=compressor)
    decoded, info = read_png_pypng(data)
    assert info["bitdepth"] == 8 * np.dtype(dtype).itemsize
    np.testing.assert_array_equal(decoded.reshape(shape), array)
    if dtype == np.uint8 or len(shape) == 2:  # Pillow decodes everything but 16-bit colour exactly
        with Image.open(io.BytesIO(data)) as image:
            np.testing.assert_array_equal(np.asarray(image).reshape(shape), array)
    # the concatenated IDAT payload is one valid zlib stream (zlib checks the Adler-32)
    assert len(zlib.decompress(_idat(data))) == shape[0] * (1 + np.prod(shape[1:]) * np.dtype(dtype).itemsize)


def _idat(data: bytes) -> bytes:
    pos, parts = 8, []
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind = data[pos + 4 : pos + 8]
        body = data[pos + 8 : pos + 8 + length]
        assert struct.unpack(">I", data[pos + 8 + length : pos + 12 + length])[0] == zlib.crc32(kind + body)
        if kind == b"IDAT":
            parts.append(body)
        pos += 12 + length
    return b"".join(parts)


def test_png_writer_threads_and_settings_give_the_same_pixels():
    rng = np.random.default_rng(8)
    array = rng.integers(0, 256, size=(200, 150, 3), dtype=np.uint8)
    one = pngwrite.encode_png(array, threads=1, band_bytes=4096)
    two = pngwrite.encode_png(array, threads=2, band_bytes=4096)
    assert one == two  # deterministic regardless of thread count
    best = pngwrite.encode_png(array, compressor="zlib", level=9, strategy=zlib.Z_DEFAULT_STRATEGY)
    fast = pngwrite.encode_png(array, compressor="zlib", threads=2, band_bytes=4096)
    for data in (one, best, fast):
        with Image.open(io.BytesIO(data)) as image:
            np.testing.assert_array_equal(np.asarray(image), array)


def test_deflate_backend_choice():
    try:
        import isal  # noqa: F401
        expected = "isal"
    except ImportError:
        expected = "zlib"
    assert pngwrite.deflate_backend() == expected
    assert pngwrite.deflate_backend("zlib") == "zlib"
    with pytest.raises(ValueError):
        pngwrite.deflate_backend("brotli")


def test_adler32_combine_matches_zlib():
    rng = np.random.default_rng(9)
    for n1, n2 in [(0, 0), (1, 0), (0, 7), (100, 65521), (70000, 3), (5, 200000)]:
        a = rng.bytes(n1)
        b = rng.bytes(n2)
        combined = pngwrite.adler32_combine(zlib.adler32(a), zlib.adler32(b), len(b))
        assert combined == zlib.adler32(a + b)


def test_write_png_is_atomic_and_refuses_bad_arrays(tmp_path):
    target = tmp_path / "a.png"
    pngwrite.write_png(target, np.zeros((4, 4, 3), np.uint8))
    assert [p.name for p in tmp_path.iterdir()] == ["a.png"]
    with pytest.raises(OutputError, match="folder does not exist"):
        pngwrite.write_png(tmp_path / "nope" / "a.png", np.zeros((4, 4), np.uint8))
    with pytest.raises(ValueError):
        pngwrite.write_png(tmp_path / "b.png", np.zeros((4, 4, 5), np.uint8))
    with pytest.raises(ValueError):
        pngwrite.write_png(tmp_path / "b.png", np.zeros((4, 4), np.float32))

    def broken_rows(r0, r1):
        if r0 > 0:
            raise RuntimeError("producer failed half-way")
        return np.zeros((r1 - r0, 64, 3), np.uint8)

    with pytest.raises(RuntimeError):
        pngwrite.write_png_rows(tmp_path / "c.png", (64, 64, 3), np.uint8, broken_rows, band_bytes=1024)
    assert [p.name for p in tmp_path.iterdir()] == ["a.png"]


# ----------------------------------------------------- wide blur kernels and extreme strengths


@pytest.mark.parametrize("shape", [(16, 24), (1, 7), (5, 1), (90, 128)])
@pytest.mark.parametrize("sigma", [9.0, 40.0, 300.0])
@pytest.mark.parametrize("wrap", [True, False])
def test_wide_blur_matches_scipy_direct_convolution(shape, sigma, wrap):
    """Kernels wider than 65 taps (and wider than the image) go through FFTs and the closed-form
    edge tails; they must give scipy's direct result (which allocates the whole kernel)."""
    from scipy import ndimage

    h = np.random.default_rng(int(sigma) + shape[0]).random(shape).astype(np.float32)
    truth = ndimage.gaussian_filter(h.astype(np.float64), sigma, truncate=4.0,
                                    mode="grid-wrap" if wrap else "nearest")
    got = normalmap.gaussian_blur(h, sigma, wrap)
    assert got.dtype == np.float32 and got.shape == shape
    np.testing.assert_allclose(got, truth, atol=2e-6)


@pytest.mark.parametrize("sigma", [1e6, 1e9, 1e300, 1.7976931348623157e308])
def test_enormous_blur_has_its_limit_values(sigma):
    h = np.random.default_rng(7).random((33, 20)).astype(np.float32)
    # tiling: every texel becomes the mean; clamping: half the kernel on each repeated edge,
    # per axis, so every texel becomes the mean of the four corners
    np.testing.assert_allclose(normalmap.gaussian_blur(h, sigma, True), h.mean(), rtol=1e-5)
    corners = (h[0, 0] + h[0, -1] + h[-1, 0] + h[-1, -1]) / 4
    np.testing.assert_allclose(normalmap.gaussian_blur(h, sigma, False), corners, rtol=1e-5)


def _ramp_with_a_plateau():
    h = np.tile(np.linspace(0.0, 1.0, 32, dtype=np.float32), (8, 1))
    h[:, 20:] = 1.0  # columns 21.. are flat
    return h


@pytest.mark.parametrize("strength", [1e16, 1e30, 3e38, 1e300, 1.7e308, -1e30, -1e308])
def test_enormous_strengths_stay_unit_and_point_along_the_slope(strength):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an overflow warning fails the test
        n = height_to_normal(_ramp_with_a_plateau(), strength=strength, wrap=False)
    assert np.isfinite(n).all()
    np.testing.assert_allclose(np.linalg.norm(n, axis=-1), 1.0, atol=1e-6)
    sign = -np.sign(strength)
    np.testing.assert_allclose(n[:, 1:19], np.broadcast_to([sign, 0.0, 0.0], (8, 18, 3)), atol=1e-6)
    np.testing.assert_array_equal(n[:, 22:], np.broadcast_to([0.0, 0.0, 1.0], (8, 10, 3)))


def test_strength_just_below_the_steep_path_agrees_with_it():
    h = _ramp_with_a_plateau()
    below = height_to_normal(h, strength=0.999e15 * 2, wrap=False)  # factor 0.999e15: float32 path
    above = height_to_normal(h, strength=1.001e15 * 2, wrap=False)  # factor 1.001e15: float64 path
    np.testing.assert_allclose(below, above, atol=1e-6)


def test_cli_strength_1e30_and_minus_1e308_write_unit_normals(tmp_path):

    pngwrite.write_png(tmp_path / "h.png", (_ramp_with_a_plateau() * 65535).astype(np.uint16))
    for strength, red in (("1e30", 0), ("-1e308", 255)):
        out = tmp_path / f"n{strength}.png"
        result = run_bumptool(["bake", "normal", "h.png", "-o", out.name, "--clamp", f"--strength={strength}"],
                              cwd=tmp_path, env=dict(os.environ, PYTHONWARNINGS="default"), timeout=120)
        assert result.returncode == 0 and result.stderr == "", result.stderr
        rgb = np.asarray(Image.open(out))
        assert (rgb[:, 1:19] == (red, 128, 128)).all()
        assert (rgb[:, 22:] == (128, 128, 255)).all()
        decoded = decode_normal(rgb, normalize=False)
        np.testing.assert_allclose(np.linalg.norm(decoded, axis=-1), 1.0, atol=0.012)


@pytest.mark.parametrize("sigma", [5e-324, 1e-300, 0.1, 0.124])
def test_tiny_blur_is_the_identity(sigma):
    """A kernel of one tap (4 sigma + 0.5 < 1): scipy divides by sigma^2, which underflows to 0."""
    h = np.random.default_rng(8).random((9, 7)).astype(np.float32)
    for wrap in (True, False):
        np.testing.assert_array_equal(normalmap.gaussian_blur(h, sigma, wrap), h)
