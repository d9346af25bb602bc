"""The derived-normals cache heals and stays bounded: damaged entries are regenerated with a
notice, entries are written atomically, the size cap evicts least recently used entries, and
``bumptool cache info|clear`` report and empty it. Every test points the cache at tmp_path."""

from __future__ import annotations

import json
import os
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from cli_contract import run_bumptool
from PIL import Image

from bumptool.errors import InputError
from bumptool.fileio import STALE_PART_SECONDS
from bumptool.preprocess import normalmap, pngwrite
from bumptool.render import assets, cache


@pytest.fixture
def cache_root(tmp_path, monkeypatch) -> Path:
    root = tmp_path / "cache"
    monkeypatch.setenv("BUMPTOOL_CACHE", str(root))
    monkeypatch.delenv(cache.CAP_ENV, raising=False)
    return root


def height_source(seed: int, size: int = 64) -> assets.TextureSource:
    rng = np.random.default_rng(seed)
    return assets.array_source((rng.random((size, size)) * 255).astype(np.uint8))


def derive(source: assets.TextureSource) -> tuple[Path, list[str]]:
    notices: list[str] = []
    return assets.derived_normal_map(source, 3.0, notices.append), notices


def expected_rgb(source: assets.TextureSource) -> np.ndarray:
    normals = normalmap.height_to_normal(assets.load_height(source), 3.0, "central", True)
    return normalmap.encode_normal(normals, 8)


def test_entry_is_the_bake_and_is_reused(cache_root):
    source = height_source(1)
    path, notices = derive(source)
    assert path.parent == cache_root / "derived-normals" and notices == []
    np.testing.assert_array_equal(np.asarray(Image.open(path)), expected_rgb(source))
    stamp = path.stat().st_mtime_ns
    os.utime(path, (1_000_000, 1_000_000))  # as if last used long ago
    again, notices = derive(source)
    assert again == path and notices == []
    assert path.stat().st_mtime_ns > stamp - 1  # a use refreshes its place in the LRU order


def _truncate(data: bytes) -> bytes:
    return data[: len(data) // 2]


def _flip_a_pixel_byte(data: bytes) -> bytes:
    damaged = bytearray(data)
    damaged[len(data) // 2] ^= 0xFF
    return bytes(damaged)


def _other_size(_: bytes) -> bytes:
    return pngwrite.encode_png(np.zeros((8, 8, 3), np.uint8))


def _short_stream(data: bytes) -> bytes:
    # a complete, valid PNG of the right size whose zlib stream holds only half the rows
    import struct
    import zlib

    def chunk(kind, payload):
        return struct.pack(">I", len(payload)) + kind + payload + struct.pack(">I", zlib.crc32(kind + payload))

    rows = b"".join(b"\0" + bytes(64 * 3) for _ in range(32))
    return (data[:8] + chunk(b"IHDR", struct.pack(">IIBBBBB", 64, 64, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b""))


@pytest.mark.parametrize(("damage", "reason"), [
    (_truncate, "truncated or corrupt"),
    (_flip_a_pixel_byte, "CRC"),
    (_other_size, "8x8 image, not the 64x64"),
    (_short_stream, "bytes its header needs"),
    (lambda data: b"", "not a PNG"),
    (lambda data: b"hello, world, not an image at all", "not a PNG"),
])
def test_damaged_entry_is_regenerated_with_a_notice(cache_root, damage, reason):
    source = height_source(2)
    path, _ = derive(source)
    path.write_bytes(damage(path.read_bytes()))
    again, notices = derive(source)
    assert again == path
    assert len(notices) == 1 and "was damaged" in notices[0] and reason in notices[0], notices
    assert str(path) in notices[0]
    np.testing.assert_array_equal(np.asarray(Image.open(path)), expected_rgb(source))
    assert cache.verify_entry(path, 64, 64) is None


def test_a_failed_write_leaves_no_entry_and_no_temporary_file(cache_root, monkeypatch):
    calls = []

    def failing(*args, **kwargs):
        calls.append(1)
        if len(calls) > 1:
            raise MemoryError("simulated failure in the middle of the write")
        return original(*args, **kwargs)

    original = normalmap._encoded_rows
    monkeypatch.setattr(normalmap, "_BAND_TEXELS", 64 * 8)  # several bands for a 64x64 map
    monkeypatch.setattr(pngwrite, "BAND_BYTES", 64 * 3 * 8)
    monkeypatch.setattr(normalmap, "_encoded_rows", failing)
    with pytest.raises(MemoryError):
        derive(height_source(3))
    assert len(calls) > 1
    assert list((cache_root / "derived-normals").iterdir()) == []


def test_stale_temporary_files_are_swept_and_fresh_ones_kept(cache_root):
    folder = cache.derived_folder()
    # atomic_output's naming: .NAME.XXXXXXXX.part (8 random characters)
    stale = folder / ".normal-abc.png.x1y2z3w4.part"
    fresh = folder / ".normal-def.png.z3w4x1y2.part"
    other = folder / "notes.txt"  # not of our naming: never touched
    odd = folder / ".normal-ghi.png.x1y2.part"  # nor this: not 8 random characters
    for path in (stale, fresh, other, odd):
        path.write_bytes(b"partial")
    old = time.time() - STALE_PART_SECONDS - 60
    for path in (stale, other, odd):
        os.utime(path, (old, old))
    derive(height_source(4))
    assert not stale.exists() and fresh.exists() and other.exists() and odd.exists()


def test_size_cap_evicts_the_least_recently_used(cache_root, monkeypatch):
    first, _ = derive(height_source(10))
    second, _ = derive(height_source(11))
    size = first.stat().st_size
    assert abs(second.stat().st_size - size) < size // 4  # random maps compress alike
    # room for about two entries; use the first again so the second is the oldest
    monkeypatch.setenv(cache.CAP_ENV, str((2.5 * size) / 2**20))
    os.utime(second, (time.time() - 100, time.time() - 100))
    os.utime(first, (time.time() - 50, time.time() - 50))
    derive(height_source(10))  # a hit: refreshes first
    third, notices = derive(height_source(12))
    assert first.exists() and third.exists() and not second.exists()
    assert any("removed 1 least recently used entry" in n for n in notices), notices
    total = sum(p.stat().st_size for p in (cache_root / "derived-normals").glob("*.png"))
    assert total <= cache.cache_cap()
    # an entry alone over the cap is kept while it is in use; everything else goes
    monkeypatch.setenv(cache.CAP_ENV, "0.001")
    fourth, _ = derive(height_source(13))
    assert [p.name for p in (cache_root / "derived-normals").glob("*.png")] == [fourth.name]


def test_cap_parsing(monkeypatch):
    for text, cap in (("", 512 << 20), ("1", 1 << 20), ("0.5", 1 << 19), ("1e308", 1 << 60)):
        monkeypatch.setenv(cache.CAP_ENV, text)
        assert cache.cache_cap() == cap


@pytest.mark.parametrize("value", ["0", "-3", "nan", "inf", "big"])
def test_bad_cap_is_refused(cache_root, monkeypatch, value):
    monkeypatch.setenv(cache.CAP_ENV, value)
    with pytest.raises(InputError, match="BUMPTOOL_CACHE_MAX_MB=.* must be a positive number"):
        derive(height_source(5))


def test_cache_folder_that_is_a_file(tmp_path, monkeypatch):
    blocker = tmp_path / "cache-file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("BUMPTOOL_CACHE", str(blocker))
    with pytest.raises(InputError, match="cannot be used as the cache folder"):
        derive(height_source(6))
    monkeypatch.setenv("BUMPTOOL_CACHE", str(tmp_path / "ok"))
    (tmp_path / "ok").mkdir()
    (tmp_path / "ok" / "derived-normals").write_text("in the way")
    with pytest.raises(InputError, match="derived-normals cache folder: it is a file"):
        derive(height_source(6))
    assert blocker.read_text() == "not a folder"


# ------------------------------------------------------------------------- the CLI, for real


def run(args: list[str], cache_path: Path, cwd: Path, **extra_env: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, BUMPTOOL_CACHE=str(cache_path), **extra_env)
    env.pop(cache.CAP_ENV, None)
    env.update(extra_env)
    return run_bumptool(args, cwd=cwd, env=env, timeout=180)


def test_cache_info_and_clear_commands(tmp_path, cache_root):
    derive(height_source(20))
    path, _ = derive(height_source(21))
    stale = cache_root / "derived-normals" / ".normal-x.png.a1b2c3d4.part"  # atomic_output naming
    stale.write_bytes(b"12345")
    old = time.time() - STALE_PART_SECONDS - 10
    os.utime(stale, (old, old))
    fresh = cache_root / "derived-normals" / ".normal-z.png.e5f6g7h8.part"  # a render writing it now
    fresh.write_bytes(b"123")
    sizes = sum(p.stat().st_size for p in (cache_root / "derived-normals").glob("normal-*.png"))
    info = run(["cache", "info", "--json"], cache_root, tmp_path, **{cache.CAP_ENV: "64"})
    assert info.returncode == 0, info.stderr
    assert json.loads(info.stdout) == {"path": str(cache_root / "derived-normals"), "entries": 2,
                                       "bytes": sizes, "cap_bytes": 64 << 20}
    text = run(["cache", "info"], cache_root, tmp_path)
    assert "entries: 2" in text.stdout and f"({sizes} bytes)" in text.stdout and "cap: 512.0 MB" in text.stdout
    cleared = run(["cache", "clear", "--json"], cache_root, tmp_path)
    assert json.loads(cleared.stdout) == {"path": str(cache_root / "derived-normals"), "removed": 3,
                                          "bytes": sizes + 5}
    assert list((cache_root / "derived-normals").iterdir()) == [fresh]
    assert json.loads(run(["cache", "info", "--json"], cache_root, tmp_path).stdout)["entries"] == 0


def test_cache_path_that_is_a_file_is_one_line_exit_2(tmp_path):
    blocker = tmp_path / "blocker"
    blocker.write_text("a file")
    for args in (["cache", "info"], ["cache", "clear"],
                 ["render", "--technique", "normal", "--size", "32x32", "--texture", "height=h.png", "--out", "o.png"]):
        pngwrite.write_png(tmp_path / "h.png", np.zeros((16, 16), np.uint8))
        result = run(args, blocker, tmp_path)
        lines = result.stderr.strip().splitlines()
        assert result.returncode == 2, result.stderr
        assert len(lines) == 1 and str(blocker) in lines[0] and "is a file" in lines[0], lines
        assert not (tmp_path / "o.png").exists()
    assert blocker.read_text() == "a file"


def test_render_heals_a_truncated_entry(tmp_path, cache_root):
    """The issue's case: a truncated entry made every later render of that height map fail."""
    y, x = np.mgrid[0:64, 0:64] / 64.0
    pngwrite.write_png(tmp_path / "bumps.png", ((0.5 + 0.5 * np.sin(x * 8 * np.pi)) * 255).astype(np.uint8))
    args = ["render", "--technique", "normal", "--size", "48x48", "--texture", "height=bumps.png"]
    first = run([*args, "--out", "a.png"], cache_root, tmp_path)
    assert first.returncode == 0, first.stderr
    (entry,) = (cache_root / "derived-normals").glob("normal-*.png")
    entry.write_bytes(entry.read_bytes()[:300])
    second = run([*args, "--out", "b.png"], cache_root, tmp_path)
    assert second.returncode == 0, second.stderr
    assert "notice:" in second.stderr and "was damaged" in second.stderr and str(entry) in second.stderr
    np.testing.assert_array_equal(np.asarray(Image.open(tmp_path / "a.png")),
                                  np.asarray(Image.open(tmp_path / "b.png")))
    assert cache.verify_entry(entry, 64, 64) is None
