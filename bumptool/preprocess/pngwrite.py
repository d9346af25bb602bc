"""Write 8/16-bit PNGs fast: a small parallel PNG encoder (Up filter, banded deflate over threads).

Pillow cannot write 16-bit RGB/RGBA PNGs and its default settings (zlib level 6, adaptive
filtering) are slow: several seconds for one 4096x4096 RGB image on a 2-core machine, against
well under half a second here. The encoder:

* every row uses PNG filter type 2 ("Up": each byte minus the byte above it), computed with one
  vectorised subtraction;
* the filtered rows are cut into bands (about 1 MiB each) deflated in parallel threads (both
  back ends release the GIL), with ISA-L level 1 through python-isal when it is installed
  (about 5x faster than zlib here, files ~10 % larger) or else the standard library's zlib at
  level 1 with strategy ``Z_RLE`` (run-length matches only: as fast as Huffman-only coding,
  yet flat areas still shrink to almost nothing);
* each band but the last ends with a sync flush (byte-aligned, no final-block bit), so the
  bands concatenate into one valid zlib stream; their Adler-32 checksums are combined
  arithmetically (:func:`adler32_combine`) and each band is its own IDAT chunk (CRC computed
  in the worker).

Files are written through :func:`bumptool.fileio.atomic_output`, so a failed or interrupted write
never leaves a partial file at the target path. Reading PNGs (and every other format) is
:mod:`bumptool.preprocess.imageio`'s.
"""

from __future__ import annotations

import os
import struct
import zlib
from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from bumptool.errors import OutputError
from bumptool.fileio import atomic_output

#: Raw bytes per compressed band (before filtering); bands are the unit of parallel work.
BAND_BYTES = 1 << 20

#: The eight bytes every PNG file starts with.
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

# CRC-32 and Adler-32: ISA-L's (SIMD: ~12x and ~5x zlib's here, the same values) when installed.
try:
    from isal.isal_zlib import adler32, crc32
except ImportError:  # pragma: no cover - isal is a dependency
    from zlib import adler32, crc32
_COLOUR_TYPES = {1: 0, 2: 4, 3: 2, 4: 6}  # channels -> PNG colour type (gray, gray+alpha, RGB, RGBA)


def adler32_combine(adler1: int, adler2: int, len2: int) -> int:
    """Adler-32 of ``A + B`` from adler32(A), adler32(B) and len(B) (zlib's adler32_combine)."""
    base = 65521
    rem = len2 % base
    sum1 = adler1 & 0xFFFF
    sum2 = (rem * sum1) % base
    sum1 = (sum1 + (adler2 & 0xFFFF) + base - 1) % base
    sum2 = (sum2 + ((adler1 >> 16) & 0xFFFF) + ((adler2 >> 16) & 0xFFFF) + base - rem) % base
    return sum1 | (sum2 << 16)


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", crc32(data, crc32(kind)))


def _check_array(array: np.ndarray) -> tuple[int, int, int, int]:
    if array.ndim == 2:
        array = array[:, :, None]
    if array.ndim != 3 or array.shape[2] not in _COLOUR_TYPES:
        raise ValueError(f"write_png takes (H, W), (H, W, 3) or (H, W, 4) arrays, not {array.shape}")
    if array.dtype not in (np.uint8, np.uint16):
        raise ValueError(f"write_png takes uint8 or uint16 arrays, not {array.dtype}")
    height, width, channels = array.shape
    if height < 1 or width < 1 or height > 2**31 - 1 or width > 2**31 - 1:
        raise ValueError(f"PNG sizes must be 1..2^31-1, not {width}x{height}")
    return height, width, channels, 8 * array.dtype.itemsize


def _raw_rows(rows: np.ndarray) -> np.ndarray:
    """(n, W, C) uint8/uint16 -> (n, W*C*bytes) uint8 in PNG byte order (big-endian samples)."""
    n = rows.shape[0]
    if rows.dtype == np.uint16:
        rows = rows.astype(">u2", copy=False)
    return np.ascontiguousarray(rows).view(np.uint8).reshape(n, -1)


def deflate_backend(compressor: str = "auto") -> str:
    """The deflate implementation :func:`write_png` uses: ``"isal"`` (python-isal's ISA-L,
    levels 0-3, ~5x faster than zlib at level 1 here) when ``compressor`` is ``"auto"`` and
    isal is installed, else ``"zlib"`` (the standard library)."""
    if compressor not in ("auto", "isal", "zlib"):
        raise ValueError(f"compressor must be auto, isal or zlib, not {compressor!r}")
    if compressor == "zlib":
        return "zlib"
    try:
        from isal import isal_zlib  # noqa: F401
    except ImportError:
        if compressor == "isal":
            raise
        return "zlib"
    return "isal"


def _deflater(backend: str, level: int | None, strategy: int | None):
    """A function(bytes, last) -> raw deflate bytes ending in a sync flush (or the final block)."""
    if backend == "isal":
        from isal import isal_zlib

        chosen = 1 if level is None else level

        def deflate(data, last: bool) -> bytes:
            compressor = isal_zlib.compressobj(chosen, isal_zlib.DEFLATED, -15)
            return compressor.compress(data) + compressor.flush(
                isal_zlib.Z_FINISH if last else isal_zlib.Z_SYNC_FLUSH)
    else:
        chosen = 1 if level is None else level
        plan = zlib.Z_RLE if strategy is None else strategy

        def deflate(data, last: bool) -> bytes:
            compressor = zlib.compressobj(chosen, zlib.DEFLATED, -15, 9, plan)
            return compressor.compress(data) + compressor.flush(
                zlib.Z_FINISH if last else zlib.Z_SYNC_FLUSH)
    return deflate


def _compress_band(
    rows: np.ndarray, previous: np.ndarray | None, last: bool, deflate
) -> tuple[bytes, int, int]:
    """Up-filter ``rows`` (given the raw row above them, or None) and deflate them.

    Returns (the IDAT chunk holding the raw deflate bytes, adler32 of the filtered bytes, their
    length); the chunk's CRC is computed here, in the worker thread.
    """
    raw = _raw_rows(rows)
    n, stride = raw.shape
    filtered = np.empty((n, stride + 1), dtype=np.uint8)
    filtered[:, 0] = 2  # filter type Up
    if previous is None:
        filtered[0, 1:] = raw[0]  # Up with the (virtual) zero row above the image
    else:
        np.subtract(raw[0], _raw_rows(previous[None])[0], out=filtered[0, 1:])
    np.subtract(raw[1:], raw[:-1], out=filtered[1:, 1:])
    data = filtered.data
    return _chunk(b"IDAT", deflate(data, last)), adler32(data), filtered.nbytes


def _band_rows(height: int, row_bytes: int, band_bytes: int | None) -> int:
    return max(1, min(height, (band_bytes or BAND_BYTES) // max(1, row_bytes)))


def _threads(threads: int | None) -> int:
    return max(1, threads if threads else (os.cpu_count() or 1))


def iter_png_chunks(
    shape: tuple[int, int, int],
    dtype: np.dtype | type,
    rows: Callable[[int, int], np.ndarray],
    *,
    compressor: str = "auto",
    level: int | None = None,
    strategy: int | None = None,
    threads: int | None = None,
    text: dict[str, str] | None = None,
    band_bytes: int | None = None,
) -> Iterable[bytes]:
    """Yield the bytes of a PNG whose rows come from ``rows(r0, r1)`` (an (r1-r0, W, C) array).

    ``shape`` is (H, W, C) with C in 1..4 and ``dtype`` uint8 or uint16. Bands of rows are
    requested, filtered and compressed in up to ``threads`` worker threads (default: every
    core); ``rows`` must therefore be safe to call from several threads at once. Each band is
    asked for one extra row above it (the "Up" filter's reference row), except the first.
    ``compressor``: see :func:`deflate_backend`; ``level``: its level (default 1: isal 0-3,
    zlib 0-9); ``strategy``: zlib's strategy (default ``Z_RLE``); ``band_bytes``: raw bytes
    per band (default :data:`BAND_BYTES`).

    Layout: IHDR, tEXt*, an IDAT with the 2-byte zlib header, one IDAT per band, an IDAT with
    the Adler-32 of the whole stream, IEND.
    """
    height, width, channels = shape
    dtype = np.dtype(dtype)
    _check_array(np.empty((1, 1, channels), dtype))
    deflate = _deflater(deflate_backend(compressor), level, strategy)
    bits = 8 * dtype.itemsize
    row_bytes = width * channels * dtype.itemsize
    step = _band_rows(height, row_bytes, band_bytes)
    starts = list(range(0, height, step))

    def work(index: int) -> tuple[bytes, int, int]:
        r0 = starts[index]
        r1 = min(height, r0 + step)
        block = rows(max(0, r0 - 1), r1)
        expected = (r1 - max(0, r0 - 1), width, channels)
        if block.ndim == 2:
            block = block[:, :, None]
        if block.shape != expected or block.dtype != dtype:
            raise ValueError(f"rows() gave {block.shape} {block.dtype}, expected {expected} {dtype}")
        previous = block[0] if r0 > 0 else None
        return _compress_band(block[1:] if r0 > 0 else block, previous,
                              index == len(starts) - 1, deflate)

    yield PNG_SIGNATURE
    yield _chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, bits, _COLOUR_TYPES[channels], 0, 0, 0))
    for key, value in (text or {}).items():
        yield _chunk(b"tEXt", key.encode("latin-1")[:79] + b"\x00" + value.encode("latin-1", "replace"))
    # zlib stream header: deflate with a 32 KiB window, "fastest" level hint (0x7801 % 31 == 0)
    yield _chunk(b"IDAT", b"\x78\x01")
    adler = 1
    workers = min(_threads(threads), len(starts))
    if workers == 1:
        results = map(work, range(len(starts)))
        executor = None
    else:
        executor = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="png")
        results = executor.map(work, range(len(starts)))
    try:
        for idat, band_adler, length in results:
            adler = adler32_combine(adler, band_adler, length)
            yield idat
    finally:
        if executor is not None:
            executor.shutdown(wait=True, cancel_futures=True)
    yield _chunk(b"IDAT", struct.pack(">I", adler))
    yield _chunk(b"IEND", b"")


def encode_png(array: np.ndarray, **options) -> bytes:
    """The PNG file bytes for ``array`` (see :func:`write_png` for shapes and ``options``)."""
    array = np.asarray(array)
    height, width, channels, _ = _check_array(array)
    view = array.reshape(height, width, channels)
    return b"".join(iter_png_chunks(view.shape, view.dtype, lambda r0, r1: view[r0:r1], **options))


def write_png(path: str | Path, array: np.ndarray, **options) -> Path:
    """Write ``array`` as a PNG file at ``path``, atomically (temporary file, then rename).

    ``array``: (H, W) grayscale, (H, W, 3) RGB or (H, W, 4) RGBA, dtype uint8 or uint16 (16-bit
    samples are stored big-endian as PNG requires). ``options`` (see :func:`iter_png_chunks`):
    ``compressor`` (auto/isal/zlib), ``level``, ``strategy``, ``threads`` (default: every core),
    ``text`` (tEXt key/value pairs), ``band_bytes``. Returns ``path``; raises OutputError if it
    cannot be written.
    """
    array = np.asarray(array)
    height, width, channels, _ = _check_array(array)
    view = array.reshape(height, width, channels)
    return write_png_rows(path, view.shape, view.dtype, lambda r0, r1: view[r0:r1], **options)


def write_png_rows(
    path: str | Path,
    shape: tuple[int, int, int],
    dtype: np.dtype | type,
    rows: Callable[[int, int], np.ndarray],
    **options,
) -> Path:
    """Like :func:`write_png`, but rows are produced on demand by ``rows(r0, r1)`` in worker
    threads (see :func:`iter_png_chunks`), so a large image never exists whole in memory."""
    path = Path(path)
    try:
        with atomic_output(path) as tmp:
            with open(tmp, "wb") as handle:
                for piece in iter_png_chunks(shape, dtype, rows, **options):
                    handle.write(piece)
    except OSError as error:
        raise OutputError(f"cannot be written ({error.strerror or error})", path) from None
    return path
