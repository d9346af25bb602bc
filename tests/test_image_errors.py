"""Bad height-map inputs through the real CLI (`python -m bumptool bake normal ...` in a subprocess).

Every case must exit with code 2, print exactly one line on stderr that names the file and the
problem, show no traceback, leave nothing at the output path (and no temporary file beside it),
and leave the input's bytes untouched (tests/cli_contract.py checks all of it).
"""

from __future__ import annotations

import os
import resource
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest
from cli_contract import assert_refused, run_bumptool, snapshot
from PIL import Image

from bumptool.preprocess import imageio, pngwrite

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def good_png_bytes() -> bytes:
    rng = np.random.default_rng(0)
    return pngwrite.encode_png((rng.random((64, 48)) * 65535).astype(np.uint16))


def bomb_header_png(width: int = 60000, height: int = 60000) -> bytes:
    """A PNG whose header claims width x height 8-bit gray pixels, with a token IDAT."""
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return PNG_SIGNATURE + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 1024)) + chunk(b"IEND", b"")


def bomb_full_png(width: int = 60000, height: int = 60000) -> bytes:
    """A real decompression bomb: a valid ~3.6 MB PNG that inflates to width*height bytes of zeros.

    One band of zero rows is deflated once and repeated (each repetition is a self-contained
    run of deflate blocks ending in a sync flush), the Adler-32 is combined arithmetically.
    """
    rows_per_band = 1000
    assert height % rows_per_band == 0
    band = b"\0" * ((width + 1) * rows_per_band)
    compressor = zlib.compressobj(9, zlib.DEFLATED, -15)
    piece = compressor.compress(band) + compressor.flush(zlib.Z_SYNC_FLUSH)
    count = height // rows_per_band
    adler, band_adler = 1, zlib.adler32(band)
    for _ in range(count):
        adler = pngwrite.adler32_combine(adler, band_adler, len(band))
    stream = b"\x78\x01" + piece * count + b"\x03\x00" + struct.pack(">I", adler)  # \x03\x00: final empty block
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return PNG_SIGNATURE + chunk(b"IHDR", ihdr) + chunk(b"IDAT", stream) + chunk(b"IEND", b"")


def float_tiff(path: Path, bad_value: float) -> None:
    h = np.random.default_rng(1).random((24, 32)).astype(np.float32)
    h[5, 7] = bad_value
    h[9, 2] = bad_value
    Image.fromarray(h).save(path)


def run_cli(args: list[str], cwd: Path, address_space: int | None = None) -> subprocess.CompletedProcess:
    """Run the CLI (optionally under an address-space limit), warnings shown."""
    env = dict(os.environ, PYTHONWARNINGS="default", COLUMNS="200")
    return run_bumptool(args, cwd=cwd, env=env, timeout=120,
                        rlimits={resource.RLIMIT_AS: address_space} if address_space else None)


def check_refused(tmp_path: Path, name: str, problem: str, *, out: str = "normal.png",
                  extra: tuple[str, ...] = (), output_preexists: bool = False,
                  address_space: int | None = None) -> str:
    """``bake normal NAME -o OUT`` in tmp_path is refused (tests/cli_contract.py), naming the
    input or the output and ``problem``."""
    before = snapshot(tmp_path)
    result = run_cli(["bake", "normal", name, "-o", out, *extra], tmp_path, address_space)
    line = assert_refused(result, problem, unchanged=before, absent=() if output_preexists else (tmp_path / out,))
    assert name in line or out in line, line
    return line


# ------------------------------------------------------------------------------------ cases


def test_missing_file(tmp_path):
    check_refused(tmp_path, "missing.png", "no such file")


def test_directory(tmp_path):
    (tmp_path / "folder.png").mkdir()
    check_refused(tmp_path, "folder.png", "is a directory")


def test_zero_byte_file(tmp_path):
    (tmp_path / "empty.png").write_bytes(b"")
    check_refused(tmp_path, "empty.png", "is empty (0 bytes)")


@pytest.mark.parametrize("name", ["notes.png", "notes.tif"])
def test_text_with_an_image_extension(tmp_path, name):
    (tmp_path / name).write_text("height map: todo\nthis is not an image\n")
    line = check_refused(tmp_path, name, "is not an image file")
    assert "looks like a text file" in line


@pytest.mark.parametrize("name", ["noise.png", "noise.tif"])
def test_random_bytes_with_an_image_extension(tmp_path, name):
    (tmp_path / name).write_bytes(np.random.default_rng(2).bytes(4096))
    check_refused(tmp_path, name, "is not an image file")


@pytest.mark.parametrize("keep", ["signature", "half-header", "header", "first-idat-bytes", "half", "all-but-20"])
def test_truncated_png(tmp_path, keep):
    data = good_png_bytes()
    cut = {"signature": 8, "half-header": 20, "header": 33, "first-idat-bytes": 60,
           "half": len(data) // 2, "all-but-20": len(data) - 20}[keep]
    (tmp_path / "cut.png").write_bytes(data[:cut])
    check_refused(tmp_path, "cut.png", "truncated or corrupt")


@pytest.mark.parametrize("variant", ["float-raw", "uint16-lzw"])
@pytest.mark.parametrize("keep", ["100-bytes", "half", "all-but-10"])
def test_truncated_tiff(tmp_path, variant, keep):
    h = np.random.default_rng(3).random((64, 64)).astype(np.float32)
    if variant == "float-raw":
        Image.fromarray(h).save(tmp_path / "full.tif")
    else:
        Image.fromarray((h * 65535).astype(np.uint16)).save(tmp_path / "full.tif", compression="tiff_lzw")
    data = (tmp_path / "full.tif").read_bytes()
    (tmp_path / "full.tif").unlink()
    cut = {"100-bytes": 100, "half": len(data) // 2, "all-but-10": len(data) - 10}[keep]
    (tmp_path / "cut.tif").write_bytes(data[:cut])
    check_refused(tmp_path, "cut.tif", "truncated or corrupt")


def test_corrupt_png_data(tmp_path):
    data = bytearray(good_png_bytes())
    data[200:260] = bytes(60)  # zeroed bytes inside the compressed data: the chunk CRC breaks
    (tmp_path / "corrupt.png").write_bytes(bytes(data))
    check_refused(tmp_path, "corrupt.png", "truncated or corrupt")


@pytest.mark.parametrize("variant", ["header-only", "real-bomb"])
def test_decompression_bomb_is_refused_without_allocating(tmp_path, variant):
    data = bomb_header_png() if variant == "header-only" else bomb_full_png()
    (tmp_path / "bomb.png").write_bytes(data)
    # 2 GiB of address space: decoding 60000x60000 (3.6 GB of pixels) cannot even be allocated,
    # so this only passes if the header is refused before Pillow allocates the image.
    line = check_refused(tmp_path, "bomb.png", "decompression bomb", address_space=2 << 30)
    assert "60000x60000" in line


def bomb_tiff(path: Path, size: int = 60000) -> None:
    """An 8x8 uncompressed TIFF whose ImageWidth/ImageLength tags are patched to claim size^2."""
    Image.fromarray(np.zeros((8, 8), np.uint8)).save(path, compression="raw")
    data = bytearray(path.read_bytes())
    assert data[:4] == b"II*\x00"
    (ifd,) = struct.unpack("<I", data[4:8])
    (count,) = struct.unpack("<H", data[ifd : ifd + 2])
    for index in range(count):
        entry = ifd + 2 + 12 * index
        tag, kind = struct.unpack("<HH", data[entry : entry + 4])
        if tag in (256, 257):  # ImageWidth, ImageLength (SHORT or LONG)
            data[entry + 2 : entry + 12] = struct.pack("<HII", 4, 1, size)
    path.write_bytes(bytes(data))


def test_tiff_bomb_header(tmp_path):
    bomb_tiff(tmp_path / "bomb.tif")
    line = check_refused(tmp_path, "bomb.tif", "decompression bomb", address_space=2 << 30)
    assert "60000x60000" in line


# The child reports its own high-water mark (VmHWM is per address space and starts afresh at
# exec, unlike ru_maxrss, which keeps the forked pytest process's size).
_PEAK_WRAPPER = """
import atexit, sys
def _peak():
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            sys.stdout.write(line.split()[1])
atexit.register(_peak)
sys.argv = ["bumptool", "bake", "normal", "bomb.png", "-o", "n.png"]
from bumptool.cli import main
main()
"""


def test_bomb_guard_memory_stays_small(tmp_path):
    (tmp_path / "bomb.png").write_bytes(bomb_full_png())
    process = subprocess.run(
        [sys.executable, "-c", _PEAK_WRAPPER],
        cwd=tmp_path, capture_output=True, text=True, timeout=120,
    )
    peak_mib = int(process.stdout.strip()) / 1024
    print(f"\npeak RSS refusing a 60000x60000 bomb: {peak_mib:.0f} MiB")
    assert process.returncode == 2, process.stderr
    assert not (tmp_path / "n.png").exists()
    # The CLI alone peaks near 50-100 MiB; decoding the bomb would need 3433 MiB.
    assert peak_mib < 250


@pytest.mark.parametrize(("value", "word"), [(float("nan"), "2 NaN"), (float("inf"), "2 infinite"),
                                             (float("-inf"), "2 infinite")])
def test_nan_or_inf_in_a_float_tiff(tmp_path, value, word):
    float_tiff(tmp_path / "height.tif", value)
    line = check_refused(tmp_path, "height.tif", word)
    assert "first at row 5, column 7" in line


def test_output_is_the_input(tmp_path):
    (tmp_path / "h.png").write_bytes(good_png_bytes())
    check_refused(tmp_path, "h.png", "is the input", out="h.png", output_preexists=True)
    (tmp_path / "sub").mkdir()
    check_refused(tmp_path, "h.png", "is the input", out="sub/../h.png", output_preexists=True,
                  extra=("--force",))
    os.link(tmp_path / "h.png", tmp_path / "sub" / "same.png")  # another name, the same file
    check_refused(tmp_path, "h.png", "is the input", out="sub/same.png", output_preexists=True,
                  extra=("--force",))


def test_output_exists_without_force(tmp_path):
    (tmp_path / "h.png").write_bytes(good_png_bytes())
    (tmp_path / "normal.png").write_bytes(b"an older bake")
    check_refused(tmp_path, "h.png", "already exists (use --force", output_preexists=True)
    assert (tmp_path / "normal.png").read_bytes() == b"an older bake"
    # ... and --force replaces it with a real PNG
    result = run_cli(["bake", "normal", "h.png", "-o", "normal.png", "--force"], tmp_path)
    assert result.returncode == 0, result.stderr
    with Image.open(tmp_path / "normal.png") as image:
        assert image.size == (48, 64) and image.mode == "RGB"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["h.png", "normal.png"]


def test_output_folder_missing(tmp_path):
    (tmp_path / "h.png").write_bytes(good_png_bytes())
    check_refused(tmp_path, "h.png", "the output folder nowhere does not exist",
                  out="nowhere/normal.png")


def test_output_not_a_png_name(tmp_path):
    (tmp_path / "h.png").write_bytes(good_png_bytes())
    check_refused(tmp_path, "h.png", "must be a .png file", out="normal.jpg")


def test_output_folder_is_a_file(tmp_path):
    (tmp_path / "h.png").write_bytes(good_png_bytes())
    (tmp_path / "file").write_bytes(b"")
    check_refused(tmp_path, "h.png", "the output folder file does not exist", out="file/normal.png")


def test_output_name_too_long(tmp_path):
    (tmp_path / "h.png").write_bytes(good_png_bytes())
    check_refused(tmp_path, "h.png", "cannot be written (File name too long)", out="n" * 300 + ".png")


def test_input_name_too_long(tmp_path):
    check_refused(tmp_path, "h" * 300 + ".png", "cannot be read (File name too long)")


def test_good_input_still_works_and_reports(tmp_path):
    (tmp_path / "h.png").write_bytes(good_png_bytes())
    result = run_cli(["bake", "normal", "h.png", "-o", "n16.png", "--bits", "16"], tmp_path)
    assert result.returncode == 0 and result.stderr == ""
    assert "48x64" in result.stdout and "16-bit" in result.stdout


# ------------------------------------------------------------- one pixel budget, short streams


def short_stream_png(width: int, height: int, rows_present: int) -> bytes:
    """A PNG with valid chunks and CRCs whose complete zlib stream holds only ``rows_present``
    of its ``height`` rows (Pillow decodes it with the missing rows left at zero)."""
    raw = b"".join(b"\0" + bytes((x * 7 + y) % 256 for x in range(width)) for y in range(rows_present))
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return PNG_SIGNATURE + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")


def test_short_image_stream_is_refused(tmp_path):
    (tmp_path / "short.png").write_bytes(short_stream_png(64, 64, 32))
    line = check_refused(tmp_path, "short.png", "truncated or corrupt")
    assert "2080 of the 4160 bytes" in line  # 32 of 64 rows of 1 + 64 bytes


def test_stream_short_by_one_byte_is_refused_and_a_full_one_is_not(tmp_path):
    raw = b"".join(b"\0" + bytes(range(16)) for _ in range(16))
    ihdr = struct.pack(">IIBBBBB", 16, 16, 8, 0, 0, 0, 0)
    for name, data in (("minus1.png", raw[:-1]), ("exact.png", raw)):
        (tmp_path / name).write_bytes(PNG_SIGNATURE + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(data))
                                      + chunk(b"IEND", b""))
    check_refused(tmp_path, "minus1.png", "truncated or corrupt")  # Pillow notices a partial row itself
    height, _ = imageio.read_height(tmp_path / "exact.png")
    np.testing.assert_array_equal(height[5], np.arange(16, dtype=np.float32) / 255)


def adam7_png(pixels: np.ndarray, passes: int = 7) -> bytes:
    """An Adam7-interlaced 8-bit gray PNG of ``pixels`` (Pillow cannot write one) whose stream
    holds the first ``passes`` passes."""
    raw = b""
    for x0, y0, dx, dy in imageio._ADAM7[:passes]:
        sub = pixels[y0::dy, x0::dx]
        if sub.size:
            raw += b"".join(b"\0" + row.tobytes() for row in sub)
    ihdr = struct.pack(">IIBBBBB", pixels.shape[1], pixels.shape[0], 8, 0, 0, 0, 1)
    return PNG_SIGNATURE + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")


def test_interlaced_png_stream_size_is_counted_per_pass(tmp_path):
    assert imageio.png_stream_bytes(11, 13, 8, 0, 1) == sum(
        rows * (1 + cols) for cols, rows in ((2, 2), (1, 2), (3, 2), (3, 4), (6, 3), (5, 7), (11, 6)))
    pixels = (np.random.default_rng(3).random((13, 11)) * 254 + 1).astype(np.uint8)
    (tmp_path / "i.png").write_bytes(adam7_png(pixels))
    height, _ = imageio.read_height(tmp_path / "i.png")  # a complete interlaced stream is accepted
    np.testing.assert_array_equal(height, pixels / np.float32(255))
    # without the last pass (the odd rows) the last row is not zero, yet rows are missing
    (tmp_path / "six.png").write_bytes(adam7_png(pixels, passes=6))
    check_refused(tmp_path, "six.png", "its image data ends after")


def test_png_whose_last_row_is_black_is_still_checked_and_read(tmp_path):
    pixels = np.full((20, 30), 90, np.uint8)
    pixels[-1] = 0
    (tmp_path / "black-last.png").write_bytes(pngwrite.encode_png(pixels))
    height, _ = imageio.read_height(tmp_path / "black-last.png")  # the full check passes
    np.testing.assert_array_equal(height[-2:, 0], np.array([90, 0], np.float32) / np.float32(255))
    (tmp_path / "short.png").write_bytes(short_stream_png(30, 20, 19))  # the 20th row missing
    check_refused(tmp_path, "short.png", "after 589 of the 620 bytes")


def test_tall_thin_png_with_a_tiny_stream_is_refused(tmp_path):
    # 1 x 100,000,000 with a 1 KB stream: over the pixel budget, refused from the header
    ihdr = struct.pack(">IIBBBBB", 1, 100_000_000, 8, 0, 0, 0, 0)
    data = PNG_SIGNATURE + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0\1" * 500)) + chunk(b"IEND", b"")
    (tmp_path / "tall.png").write_bytes(data)
    line = check_refused(tmp_path, "tall.png", "over the limit of 67108864 pixels")
    assert "1x100000000" in line
    # 1 x 1,000,000 is within the budget, but its 1 KB stream holds 1000 of the rows
    ihdr = struct.pack(">IIBBBBB", 1, 1_000_000, 8, 0, 0, 0, 0)
    (tmp_path / "thin.png").write_bytes(PNG_SIGNATURE + chunk(b"IHDR", ihdr)
                                        + chunk(b"IDAT", zlib.compress(b"\0\1" * 1000)) + chunk(b"IEND", b""))
    check_refused(tmp_path, "thin.png", "after 2000 of the 2000000 bytes")


def test_budget_applies_to_every_format_and_follows_the_environment(tmp_path, monkeypatch):
    rng = np.random.default_rng(4)
    pixels = (rng.random((40, 50)) * 255).astype(np.uint8)
    for name in ("h.png", "h.tif", "h.bmp"):
        Image.fromarray(pixels).save(tmp_path / name)
    monkeypatch.setenv("BUMPTOOL_MAX_PIXELS", "1999")  # 50 x 40 = 2000 pixels: one over
    for name in ("h.png", "h.tif", "h.bmp"):
        with pytest.raises(imageio.InputError, match="50x40 = 2000 pixels, over the limit of 1999"):
            imageio.read_height(tmp_path / name)
        with pytest.raises(imageio.InputError, match="over the limit of 1999"):
            imageio.open_image(tmp_path / name)
    monkeypatch.setenv("BUMPTOOL_MAX_PIXELS", "2000")
    for name in ("h.png", "h.tif", "h.bmp"):
        assert imageio.read_height(tmp_path / name)[0].shape == (40, 50)
    for bad in ("0", "-5", "1e6", "lots"):
        monkeypatch.setenv("BUMPTOOL_MAX_PIXELS", bad)
        with pytest.raises(imageio.InputError, match="BUMPTOOL_MAX_PIXELS=.* must be a positive whole number"):
            imageio.read_height(tmp_path / "h.png")


def test_huge_blur_is_bounded_by_the_image(tmp_path):
    rng = np.random.default_rng(5)
    (tmp_path / "h.png").write_bytes(pngwrite.encode_png((rng.random((48, 64)) * 65535).astype(np.uint16)))
    result = run_cli(["bake", "normal", "h.png", "-o", "n.png", "--blur", "1e9"], tmp_path, address_space=2 << 30)
    assert result.returncode == 0 and result.stderr == "", result.stderr
    with Image.open(tmp_path / "n.png") as image:
        normal = np.asarray(image)
    # sigma 1e9 on a tiling map: every texel becomes the mean, so the map is flat
    assert (normal == (128, 128, 255)).all()


def test_stream_counter_drains_output_pending_after_its_input(monkeypatch):
    """Fed a byte at a time with a small output piece, zlib often holds output back after taking
    a byte (a long match); the counter must count all of it, and nothing more."""
    monkeypatch.setattr(imageio, "_INFLATE_PIECE", 64)
    raw = bytes(20_000) + bytes(range(256)) * 8
    stream = zlib.compress(raw, 9)
    counter = imageio._StreamCounter(len(raw))
    for i in range(len(stream)):
        counter.feed(stream[i:i + 1])
    assert counter.inflated == len(raw) and counter.problem() is None
    short = imageio._StreamCounter(len(raw) + 1)
    short.feed(stream)
    assert "after 22048 of the 22049 bytes" in short.problem()
