"""bake height (normal -> height), bake ao (AO, cavity, curvature) and inspect normal (convention
guess), each against analytic heights baked by bake normal."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from cli_contract import run_bumptool
from PIL import Image

from bumptool.preprocess import heightfield, imageio, normalmap, occlusion, pngwrite

SIZE = 128


def grid(size: int = SIZE):
    index = np.arange(size, dtype=np.float64)
    return index[None, :], -index[:, None]  # x right, y up the image


def sines(size: int = SIZE, seed: int = 0) -> np.ndarray:
    """A tileable sum of sines in [0.1, 0.9], with mixed terms (d2h/dxdy != 0)."""
    x, y = grid(size)
    rng = np.random.default_rng(seed)
    w = 2.0 * np.pi / size
    h = np.zeros((size, size))
    for _ in range(4):
        kx, ky = rng.integers(1, 6, size=2)
        h += rng.uniform(0.05, 0.12) * np.sin(w * (kx * x + ky * y) + rng.uniform(0, 2 * np.pi))
    h += 0.1 * np.sin(2 * w * x) * np.sin(3 * w * y)
    return 0.5 + 0.4 * h / np.abs(h).max()


def non_tiling(size: int = SIZE) -> np.ndarray:
    x, y = grid(size)
    return 0.2 + 0.004 * x + 0.15 * np.sin(0.13 * x) * np.cos(0.09 * y - 0.4)


def save_height(path: Path, h: np.ndarray) -> Path:
    pngwrite.write_png(path, np.rint(np.clip(h, 0, 1) * 65535).astype(np.uint16))
    return path


def baked_normal(tmp_path: Path, h: np.ndarray, name: str = "n.png", **options) -> Path:
    source = save_height(tmp_path / f"{name}.height.png", h)
    normalmap.bake_normal_file(source, tmp_path / name, **options)
    return tmp_path / name


def restored(report: dict) -> np.ndarray:
    """The integrated height in height units (value * range + minimum), mean 0."""
    values = np.asarray(Image.open(report["output"]), dtype=np.float64) / (2 ** report["bits"] - 1)
    h = values * report["range"] + report["minimum"]
    return h - h.mean()


def errors(result: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    """(correlation, max abs error) of two heights after removing their means."""
    truth = truth - truth.mean()
    return float(np.corrcoef(result.ravel(), truth.ravel())[0, 1]), float(np.abs(result - truth).max())


def run_cli(args: list[str], cwd: Path) -> tuple[int, str, str]:
    process = run_bumptool(args, cwd=cwd, timeout=120)
    return process.returncode, process.stdout, process.stderr


# ------------------------------------------------------------------------------ bake height


@pytest.mark.parametrize(
    "filter, max_error",
    # spectral: bake normal's central slopes are sin(w)/w of the true ones (w <= 2 pi 6 / 128:
    # <= 1.5 % low), the ideal integral gives that back; central, sobel: the exact inverse of
    # that bake normal filter (1e-6 without rounding), so only the 16-bit rounding is left
    # (measured 2.5e-5 central; 1.5e-3 sobel, whose response vanishes along the Nyquist lines,
    # so the rounding noise next to them is amplified).
    [("spectral", 0.012), ("central", 2e-4), ("sobel", 3e-3)],
)
def test_round_trip_of_a_tileable_height(tmp_path, filter, max_error):
    h = sines()
    normal = baked_normal(tmp_path, h, strength=4.0, bits=16,
                          filter="central" if filter == "spectral" else filter)
    report = heightfield.bake_height_file(normal, tmp_path / "h.png", strength=4.0, filter=filter)
    correlation, worst = errors(restored(report), h)
    assert correlation > 0.9999
    assert worst < max_error
    # the scale is reported in bake normal's height units: the original range comes back
    assert report["range"] == pytest.approx(h.max() - h.min(), rel=0.02)


def test_strength_divides_the_heights(tmp_path):
    h = sines(seed=3)
    normal = baked_normal(tmp_path, h, strength=4.0, bits=16)
    at4 = heightfield.bake_height_file(normal, tmp_path / "a.png", strength=4.0)
    at8 = heightfield.bake_height_file(normal, tmp_path / "b.png", strength=8.0)
    assert at8["range"] == pytest.approx(at4["range"] / 2, rel=1e-5)


def test_directx_map_integrates_to_the_same_height(tmp_path):
    h = sines(seed=1)
    opengl = baked_normal(tmp_path, h, "gl.png", strength=4.0, bits=16)
    directx = baked_normal(tmp_path, h, "dx.png", strength=4.0, bits=16, convention="directx")
    right = heightfield.bake_height_file(directx, tmp_path / "dx_h.png", strength=4.0, convention="directx")
    reference = heightfield.bake_height_file(opengl, tmp_path / "gl_h.png", strength=4.0)
    assert np.abs(restored(right) - restored(reference)).max() < 2e-4
    wrong = heightfield.bake_height_file(directx, tmp_path / "wrong.png", strength=4.0)
    assert errors(restored(wrong), h)[0] < 0.9  # the wrong convention is visibly wrong


def test_clamp_integrates_a_map_that_does_not_tile(tmp_path):
    h = non_tiling()
    normal = baked_normal(tmp_path, h, strength=4.0, bits=16, wrap=False)
    exact = heightfield.bake_height_file(normal, tmp_path / "c.png", strength=4.0, wrap=False, filter="central")
    correlation, worst = errors(restored(exact), h)
    assert correlation > 0.99999 and worst < 2e-4  # measured 3.4e-5: the 16-bit rounding
    mirrored = heightfield.bake_height_file(normal, tmp_path / "s.png", strength=4.0, wrap=False)
    assert errors(restored(mirrored), h)[1] < 0.02
    periodic = heightfield.bake_height_file(normal, tmp_path / "p.png", strength=4.0, filter="central")
    assert errors(restored(periodic), h)[1] > 0.1  # wrapping a ramp folds it: why --clamp exists


def test_two_channel_map_rebuilds_z(tmp_path):
    h = sines(seed=2)
    normal = baked_normal(tmp_path, h, strength=4.0, bits=16)
    rg = np.asarray(Image.open(normal)).copy()
    rg[..., 2] = 0
    Image.fromarray(rg).save(tmp_path / "rg.png")
    notices: list[str] = []
    report = heightfield.bake_height_file(tmp_path / "rg.png", tmp_path / "h.png", strength=4.0,
                                          notice=notices.append)
    assert any("two-channel" in message for message in notices)
    assert errors(restored(report), h)[0] > 0.999


def test_bake_height_cli_and_refusals(tmp_path):
    normal = baked_normal(tmp_path, sines(64), strength=2.0)
    code, stdout, stderr = run_cli(["bake", "height", "n.png", "-o", "h.png", "--strength", "2",
                                    "--bits", "8", "--json"], tmp_path)
    assert code == 0, stderr
    report = json.loads(stdout)
    assert report["bits"] == 8 and Image.open(tmp_path / "h.png").mode == "L"
    before = normal.read_bytes()
    (tmp_path / "notes.txt").write_text("not a normal map\n")
    damaged = bytearray(baked_normal(tmp_path, sines(64), "n16.png", bits=16).read_bytes())
    damaged[200] ^= 0xFF  # inside the pixel data: the chunk CRC no longer matches
    (tmp_path / "damaged.png").write_bytes(bytes(damaged))
    cases = [
        (["bake", "height", "notes.txt", "-o", "x.png"], "not an image"),
        (["bake", "height", "damaged.png", "-o", "x.png"], "CRC"),
        (["bake", "height", "missing.png", "-o", "x.png"], "no such file"),
        (["bake", "height", "n.png.height.png", "-o", "x.png"], "grayscale"),  # a height map
        (["bake", "height", "n.png", "-o", "n.png"], "is the input"),
        (["bake", "height", "n.png", "-o", "h.png"], "already exists"),
        (["bake", "height", "n.png", "-o", "x.tif"], ".png"),
        (["bake", "height", "n.png", "-o", "x.png", "--strength", "0"], "--strength"),
    ]
    for args, problem in cases:
        code, stdout, stderr = run_cli(args, tmp_path)
        lines = stderr.strip().splitlines()
        assert code == 2 and len(lines) == 1 and problem in lines[0], (args, stderr)
        assert "Traceback" not in stderr
    assert not (tmp_path / "x.png").exists() and not (tmp_path / "x.tif").exists()
    assert normal.read_bytes() == before


# ------------------------------------------------------------------------------ inspect normal


def mixed_fields():
    x, y = grid(96)
    w = 2.0 * np.pi / 96
    yield sines(96, seed=4)
    yield 0.5 + 0.3 * np.sin(w * x) * np.cos(2 * w * y)
    r2 = (x - 48.0) ** 2 + (y + 48.0) ** 2
    yield 0.2 + 0.6 * np.exp(-r2 / (2 * 12.0**2)) * (x > 30)  # a cut bump: sharp and smooth parts


@pytest.mark.parametrize("convention", ["opengl", "directx"])
@pytest.mark.parametrize("bits", [8, 16])
def test_inspect_guesses_the_convention(tmp_path, convention, bits):
    for index, h in enumerate(mixed_fields()):
        name = f"{index}.png"
        normal = baked_normal(tmp_path, h, name, strength=3.0, bits=bits, convention=convention)
        report = heightfield.inspect_normal_file(normal)
        assert report["guess"] == convention, (index, report)
        assert report["confidence"] > (0.6 if bits == 8 else 0.95), (index, report)


def test_inspect_is_undecided_without_mixed_slopes(tmp_path):
    x, y = grid(64)
    flat = baked_normal(tmp_path, np.full((64, 64), 0.5), "flat.png")
    separable = baked_normal(tmp_path, 0.5 + 0.2 * np.sin(0.3 * x) + 0.2 * np.cos(0.2 * y), "sep.png",
                             strength=4.0)
    for normal in (flat, separable):
        report = heightfield.inspect_normal_file(normal)
        assert report["guess"] == "undecided", report
    code, stdout, _ = run_cli(["inspect", "normal", "flat.png", "--json"], tmp_path)
    assert code == 0 and json.loads(stdout)["guess"] == "undecided"


# ------------------------------------------------------------------------------ AO


def pit(depth_texels: float, size: int = 64, radius: float = 5.5) -> np.ndarray:
    """A flat plateau at height 1 with a flat-bottomed round pit; heights in texels."""
    index = np.arange(size)
    r = np.hypot(index[:, None] - size // 2, index[None, :] - size // 2)
    return np.where(r < radius, 0.0, 1.0) * depth_texels


def test_ao_of_flat_and_sloped_planes_is_one():
    assert np.abs(occlusion.ambient_occlusion(np.full((64, 64), 0.3), 8, depth=20) - 1).max() < 1e-6
    x, y = grid(64)
    plane = 0.1 + 0.006 * x + 0.004 * y + 0.5
    ao = occlusion.ambient_occlusion(plane, 6, depth=40, wrap=False)  # slopes 0.24 and 0.16
    assert np.abs(ao[8:-8, 8:-8] - 1).max() < 1e-5


def test_ao_at_the_bottom_of_a_pit_is_analytic_and_monotone_in_depth():
    centres = []
    for depth in (1.0, 2.0, 4.0, 8.0):
        ao = occlusion.ambient_occlusion(pit(1.0), 8, depth=depth)
        # walls at 5.5..6.5 texels (the first sample past the rim) rising `depth` all round:
        # horizon elevation t with tan t = depth / distance, cosine-weighted AO cos^2 t
        low, high = 1 / (1 + (depth / 5.5) ** 2), 1 / (1 + (depth / 6.5) ** 2)
        assert low - 1e-4 <= ao[32, 32] <= high + 1e-4, (depth, ao[32, 32])
        assert ao[32, 32] < ao[2, 2] == pytest.approx(1.0, abs=1e-6)  # darker than the plateau
        centres.append(ao[32, 32])
    assert np.all(np.diff(centres) < 0)


def test_ao_radius_limits_the_search():
    ao = occlusion.ambient_occlusion(pit(1.0, radius=10.5), 8, depth=8)  # walls beyond the radius
    assert ao[32, 32] == pytest.approx(1.0, abs=1e-6)


def test_bad_radius_is_refused(tmp_path):
    for radius in (0.0, -2.0, math.inf):
        with pytest.raises(ValueError):
            occlusion.ambient_occlusion(pit(1.0), radius)
    save_height(tmp_path / "h.png", pit(1.0))
    for radius in ("0", "-2"):
        code, stdout, stderr = run_cli(["bake", "ao", "h.png", "-o", "ao.png", "--radius", radius], tmp_path)
        lines = stderr.strip().splitlines()
        assert code == 2 and len(lines) == 1 and "--radius" in lines[0], stderr
        assert not (tmp_path / "ao.png").exists()


def test_bake_ao_file_writes_the_values(tmp_path):
    save_height(tmp_path / "h.png", pit(1.0))
    report = occlusion.bake_relief_file(tmp_path / "h.png", tmp_path / "ao.png", radius=8, depth=4, bits=16)
    written = np.asarray(Image.open(tmp_path / "ao.png"), dtype=np.float64) / 65535
    expected = occlusion.ambient_occlusion(pit(1.0), 8, depth=4)
    assert np.abs(written - expected).max() <= 0.5 / 65535 + 1e-6
    assert report["min"] == pytest.approx(expected.min(), abs=1e-6) and report["max"] == 1.0


# ------------------------------------------------------------------------------ cavity, curvature


def cosine_bumps(size: int = 128, period: int = 64, amplitude: float = 0.2):
    x, y = grid(size)
    w = 2 * np.pi / period
    return 0.5 + amplitude * np.cos(w * x) * np.cos(w * y), w


def test_curvature_of_a_cosine_field():
    h, w = cosine_bumps()
    radius, depth = 4.0, 2.0
    kappa = occlusion.curvature(h, radius, depth)
    # the blur (sigma = radius / 2) scales cos(wx)cos(wy) by exp(-sigma^2 w^2); at a peak the
    # slopes are 0 and the divergence of the normals is -laplacian = 2 w^2 A depth (convex: > 0)
    expected = 2 * w**2 * 0.2 * depth * math.exp(-((radius / 2) ** 2) * w**2)
    assert kappa[0, 0] == pytest.approx(expected, rel=0.01)
    assert kappa[0, 32] == pytest.approx(-expected, rel=0.01)  # a pit: concave
    mapped = occlusion.relief_map(h, "curvature", radius, depth)
    assert mapped[0, 0] == pytest.approx(0.5 + 0.5 * math.tanh(radius * expected / 2), rel=1e-3)
    assert np.all(occlusion.relief_map(np.full((32, 32), 0.7), "curvature", radius, depth) == 0.5)


def test_cavity_of_a_cosine_field():
    h, w = cosine_bumps()
    radius, depth = 8.0, 3.0
    cav = occlusion.cavity(h, radius, depth)
    expected = 0.2 * depth * (1 - math.exp(-((radius / 2) ** 2) * w**2))
    assert cav[0, 0] == pytest.approx(expected, rel=0.01)
    assert cav[0, 32] == pytest.approx(-expected, rel=0.01)
    mapped = occlusion.relief_map(h, "cavity", radius, depth)
    assert mapped[0, 32] == pytest.approx(0.5 - 0.5 * math.tanh(expected / radius), rel=1e-3)


# ------------------------------------------------------------------------------ 16-bit colour PNGs


def png_with_filters(samples: np.ndarray, kinds: list[int]) -> bytes:
    """A 16-bit RGB PNG of ``samples`` (H, W, 3) uint16 whose row r uses filter kinds[r % len]:
    0 None, 1 Sub, 2 Up; any other kind is written with that type byte but unfiltered bytes
    (a valid PNG whose pixels differ from ``samples``)."""
    import struct
    import zlib

    raw = samples.astype(">u2").view(np.uint8).reshape(samples.shape[0], -1)
    rows = []
    for r, line in enumerate(raw):
        kind = kinds[r % len(kinds)]
        filtered = line.copy()
        if kind == 1:
            filtered[6:] = line[6:] - line[:-6]
        elif kind == 2 and r:
            filtered = line - raw[r - 1]
        rows.append(bytes([kind]) + filtered.tobytes())
    height, width = samples.shape[:2]

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 16, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(b"".join(rows))) + chunk(b"IEND", b""))


def test_16_bit_colour_pngs_keep_16_bits(tmp_path):
    samples = (np.random.default_rng(5).random((9, 7, 3)) * 65535).astype(np.uint16)
    (tmp_path / "mixed.png").write_bytes(png_with_filters(samples, [0, 1, 2, 1, 2]))
    encoded, bits, notices = heightfield.read_normal_map(tmp_path / "mixed.png")
    assert bits == 16 and not notices
    assert np.array_equal(np.rint(encoded * 65535).astype(np.uint16), samples)
    (tmp_path / "paeth.png").write_bytes(png_with_filters(samples, [0, 4]))
    encoded, bits, notices = heightfield.read_normal_map(tmp_path / "paeth.png")
    assert bits == 8 and "8-bit precision" in notices[0]  # Pillow's fallback, announced


# ------------------------------------------------------------------------------ --channel


def test_height_from_one_channel(tmp_path):
    h = sines(64, seed=6)
    gray = save_height(tmp_path / "gray.png", h)
    codes = np.rint(h * 255).astype(np.uint8)
    noise = np.random.default_rng(7).integers(0, 256, (64, 64, 3), dtype=np.uint8)
    Image.fromarray(np.dstack([noise, codes])).save(tmp_path / "packed.png")  # height in alpha
    Image.fromarray(np.dstack([noise[..., 0], codes, noise[..., 1]])).save(tmp_path / "green.png")
    field, notices = imageio.read_height(tmp_path / "packed.png", "a")
    assert np.array_equal(field, codes / np.float32(255)) and not notices
    assert np.array_equal(imageio.read_height(tmp_path / "green.png", "g")[0], field)
    assert np.array_equal(imageio.read_height(gray, "r")[0], imageio.read_height(gray)[0])
    code, _, stderr = run_cli(["bake", "normal", "packed.png", "-o", "n.png", "--channel", "a"], tmp_path)
    assert code == 0, stderr
    expected = normalmap.encode_normal(normalmap.height_to_normal(codes / np.float32(255)))
    assert np.array_equal(np.asarray(Image.open(tmp_path / "n.png")), expected)
    code, _, stderr = run_cli(["bake", "normal", "green.png", "-o", "x.png", "--channel", "a"], tmp_path)
    assert code == 2 and len(stderr.strip().splitlines()) == 1 and "no alpha channel" in stderr
    assert not (tmp_path / "x.png").exists()


def test_ao_reports_progress_up_to_every_row():
    calls: list[tuple[int, int, str]] = []
    occlusion.ambient_occlusion(pit(1.0, size=300), 4, depth=2, threads=2,
                                progress=lambda done, total, message: calls.append((done, total, message)))
    assert len(calls) > 1 and calls[-1][:2] == (300, 300)
    assert [done for done, _, _ in calls] == sorted(done for done, _, _ in calls)
