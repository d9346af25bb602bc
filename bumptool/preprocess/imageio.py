"""Read height maps and textures safely (Pillow, tifffile, OpenEXR, with clear errors) and write OpenEXR.

Reading goes through Pillow: any format it opens is accepted, with a decompression-bomb guard that
refuses oversized headers before any pixel memory is allocated, and with one-line
:class:`~bumptool.errors.InputError` messages for every way a file can be bad. TIFFs go through
tifffile where it can, OpenEXR files through the OpenEXR binding, bumptool's own PNGs through a
fast numpy path (:func:`read_png_simple`).

PNGs are written by the encoder in :mod:`bumptool.preprocess.pngwrite`; OpenEXR files by
:func:`write_exr` here, through :func:`bumptool.fileio.atomic_output`, so a failed or interrupted
write never leaves a partial file at the target path.
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
import struct
import sys
import warnings
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from bumptool.errors import InputError, OutputError, check_choice
from bumptool.fileio import atomic_output, check_input_file
from bumptool.preprocess.choices import HEIGHT_CHANNELS
from bumptool.preprocess.pngwrite import PNG_SIGNATURE, crc32

#: The suffixes of the image files bumptool reads (:func:`read_height`; every one but ``.exr``
#: through :func:`open_image` too): what a folder of height maps contributes to a batch.
IMAGE_SUFFIXES = (".png", ".tif", ".tiff", ".exr", ".jpg", ".jpeg", ".bmp", ".tga", ".webp")

#: Rec. 709 luma weights used to turn RGB(A) height maps into one channel (applied to the stored,
#: gamma-encoded values, as image editors do for "desaturate (luminance)").
LUMA_WEIGHTS = (0.2126, 0.7152, 0.0722)


# --------------------------------------------------------------------------------------------
# reading


#: The pixel budget for every image bumptool decodes (bake normal, render/scene/viewer textures):
#: 8192 x 8192. At this size a height map is 256 MiB as float32; 13000^2 would be 5 GB in the
#: renderer. ``BUMPTOOL_MAX_PIXELS`` (a positive integer) raises or lowers it.
DEFAULT_MAX_PIXELS = 8192 * 8192
MAX_PIXELS_ENV = "BUMPTOOL_MAX_PIXELS"


def max_pixels() -> int:
    """The largest image (width*height) bumptool decodes: ``BUMPTOOL_MAX_PIXELS`` or
    :data:`DEFAULT_MAX_PIXELS`. A value that is not a positive integer is an InputError."""
    text = os.environ.get(MAX_PIXELS_ENV, "").strip()
    if not text:
        return DEFAULT_MAX_PIXELS
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise InputError(f"{MAX_PIXELS_ENV}={text!r} must be a positive whole number of pixels")
    return value


def check_pixel_budget(width: int, height: int, path: str | Path | None = None) -> None:
    """Raise InputError when a ``width`` x ``height`` image is over :func:`max_pixels`: the one
    check every image input goes through, from the header, before pixel memory is allocated."""
    limit = max_pixels()
    if width * height > limit:
        raise InputError(
            f"image header claims {width}x{height} = {width * height} pixels, over the limit of "
            f"{limit} pixels (possible decompression bomb; {MAX_PIXELS_ENV} sets the limit); "
            "refusing to decode it", path)


def _bomb_message(path: Path, pillow_message: str) -> str:
    size = _png_header_size(path)
    claims = f"{size[0]}x{size[1]} = {size[0] * size[1]} pixels" if size else None
    numbers = re.findall(r"\d+", pillow_message)
    if claims is None and numbers:
        claims = f"{numbers[0]} pixels"
    limit = numbers[1] if len(numbers) > 1 else str(max_pixels())
    return (
        f"image header claims {claims or 'too many pixels'}, over the limit of {limit} pixels "
        "(possible decompression bomb); refusing to decode it"
    )


def _png_header_size(path: Path) -> tuple[int, int] | None:
    """Width and height from a PNG's IHDR, or None if ``path`` does not start like a PNG."""
    try:
        with open(path, "rb") as handle:
            head = handle.read(24)
    except OSError:
        return None
    if len(head) == 24 and head[:8] == PNG_SIGNATURE and head[12:16] == b"IHDR":
        return struct.unpack(">II", head[16:24])
    return None


def _head(path: Path, count: int = 512) -> bytes:
    try:
        with open(path, "rb") as handle:
            return handle.read(count)
    except OSError:
        return b""


def _looks_like_text(head: bytes) -> bool:
    try:
        text = head.decode("utf-8")
    except UnicodeDecodeError:
        try:  # the 512-byte sample may end inside a multi-byte character
            text = head[:-3].decode("utf-8")
        except UnicodeDecodeError:
            return False
    return bool(text) and all(ch.isprintable() or ch in "\r\n\t\f" for ch in text)


_MAGIC = {  # leading bytes -> format name, to explain files Pillow cannot identify
    PNG_SIGNATURE: "PNG",
    b"II*\x00": "TIFF",
    b"MM\x00*": "TIFF",
    b"\xff\xd8\xff": "JPEG",
    b"GIF8": "GIF",
    b"BM": "BMP",
}


def _unidentified_message(path: Path) -> str:
    head = _head(path)
    for magic, name in _MAGIC.items():
        if head.startswith(magic):
            return f"is truncated or corrupt: it starts like a {name} file but its header cannot be read"
    if head[:4] == b"RIFF" and head[8:12] == b"WEBP":
        return "is truncated or corrupt: it starts like a WebP file but its header cannot be read"
    hint = "; it looks like a text file" if _looks_like_text(head) else ""
    return f"is not an image file bumptool can read (Pillow does not recognise its contents{hint})"


_PNG_CHANNELS = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}  # PNG colour type -> samples per pixel
# Adam7 passes: (first column, first row, column step, row step)
_ADAM7 = ((0, 0, 8, 8), (4, 0, 8, 8), (0, 4, 4, 8), (2, 0, 4, 4), (0, 2, 2, 4), (1, 0, 2, 2), (0, 1, 1, 2))


def png_stream_bytes(width: int, height: int, depth: int, colour: int, interlace: int) -> int:
    """How many bytes the inflated IDAT stream of such a PNG holds: a filter byte plus the packed
    samples of every row (of every Adam7 pass when ``interlace`` is 1)."""
    bits = depth * _PNG_CHANNELS.get(colour, 4)
    passes = _ADAM7 if interlace == 1 else ((0, 0, 1, 1),)
    total = 0
    for x0, y0, dx, dy in passes:
        columns = (width - x0 + dx - 1) // dx if width > x0 else 0
        rows = (height - y0 + dy - 1) // dy if height > y0 else 0
        if columns and rows:
            total += rows * (1 + (columns * bits + 7) // 8)
    return total


_INFLATE_PIECE = 1 << 20  # bytes of inflated output held at a time


class _StreamCounter:
    """Inflates PNG image data piece by piece, keeping only the count of bytes it holds."""

    def __init__(self, expected: int) -> None:
        self.expected = expected
        self.inflated = 0
        self.inflater = zlib.decompressobj()
        self.error: str | None = None

    def feed(self, data: bytes) -> None:
        if self.error is not None or self.inflater.eof:
            return
        try:
            while True:
                piece = self.inflater.decompress(data, _INFLATE_PIECE)
                self.inflated += len(piece)
                if self.inflater.eof or self.inflated > self.expected:
                    return
                data = self.inflater.unconsumed_tail
                if not data and len(piece) < _INFLATE_PIECE:  # a full piece may leave output pending
                    return
        except zlib.error as error:
            self.error = str(error)

    def problem(self) -> str | None:
        """Why the stream cannot fill the image, or None when it holds every row."""
        if self.error is not None:
            return f"is truncated or corrupt: its image data cannot be inflated ({self.error})"
        if self.inflated < self.expected:
            ends = "ends" if self.inflater.eof else "stops without the end of its zlib stream"
            return (f"is truncated or corrupt: its image data {ends} after {self.inflated} of the "
                    f"{self.expected} bytes its header needs (rows would be missing)")
        if not self.inflater.eof:
            return "is truncated or corrupt: its image data stops without the end of its zlib stream"
        return None


def check_png_structure(path: str | Path, stream: bool = False) -> None:
    """If ``path`` starts with the PNG signature, walk its chunks and raise InputError unless
    every chunk fits in the file, every chunk's CRC-32 matches its data, the list ends with
    IEND and the header's size is within :func:`max_pixels`; with ``stream``, also unless the
    image data (the IDAT zlib stream) holds every row the header declares. Pillow decodes a PNG
    that lost its last bytes, whose pixel data was damaged, or whose zlib stream ends early (the
    missing rows come out zero) without complaint; this catches all three, and refuses an
    oversized header before inflating anything. Costs one CRC-32 pass over the file (~60 ms for
    28 MB here), and with ``stream`` one inflate pass that keeps no pixels (as long as Pillow's
    own decode: ~0.8 s for a noisy 4096x4096 16-bit PNG)."""
    path = Path(path)
    size = path.stat().st_size
    counter: _StreamCounter | None = None
    with open(path, "rb") as handle:
        if handle.read(8) != PNG_SIGNATURE:
            return
        position = 8
        while True:
            head = handle.read(8)
            if len(head) < 8:
                raise InputError(
                    f"is truncated or corrupt: the PNG ends at byte {size}, without the IEND "
                    "chunk that ends every PNG", path)
            length, kind = struct.unpack(">I4s", head)
            name = kind.decode("latin-1") if kind.isalpha() else repr(kind)
            end = position + 12 + length
            if length > 2**31 - 1 or end > size:
                raise InputError(
                    f"is truncated or corrupt: its {name} chunk at byte {position} needs "
                    f"{end} bytes, the file has {size}", path)
            crc = crc32(kind)
            remaining = length
            while remaining:
                piece = handle.read(min(remaining, 1 << 20))
                crc = crc32(piece, crc)
                remaining -= len(piece)
                if kind == b"IHDR" and counter is None and len(piece) >= 13:
                    width, height, depth, colour, _, _, interlace = struct.unpack(">IIBBBBB", piece[:13])
                    check_pixel_budget(width, height, path)
                    if stream:
                        counter = _StreamCounter(png_stream_bytes(width, height, depth, colour, interlace))
                elif kind == b"IDAT" and counter is not None:
                    counter.feed(piece)
            (stored,) = struct.unpack(">I", handle.read(4))
            if stored != crc:
                raise InputError(
                    f"is truncated or corrupt: the CRC of its {name} chunk at byte {position} "
                    "does not match the chunk's data (the file is damaged)", path)
            if kind == b"IEND":
                break
            position = end
    problem = counter.problem() if counter is not None else None
    if problem is not None:
        raise InputError(problem, path)


@contextlib.contextmanager
def _quiet_stderr() -> Iterator[None]:
    """Silence file descriptor 2 for the duration (libtiff prints its complaints there from C;
    bumptool reports the problem itself, as one line). Used only around TIFF decoding."""
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError, AttributeError):
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)


def open_image(path: str | Path):
    """Open ``path`` with Pillow and decode its first frame; every failure becomes InputError.

    Checks that the file exists and is a non-empty regular file, refuses images larger than
    :func:`max_pixels` from the header alone (nothing is allocated for a 60000x60000 PNG),
    refuses a PNG whose image data is shorter than its header declares, and
    turns unrecognised, truncated or corrupt files into one-line errors naming the file.
    Returns the loaded ``PIL.Image.Image``, turned upright as its EXIF orientation tag says.
    """
    from PIL import Image, UnidentifiedImageError

    try:
        path = check_input_file(path)
        check_png_structure(path)
    except OSError as error:  # e.g. a name too long to stat, an I/O error
        raise InputError(f"cannot be read ({error.strerror or error})", path) from None
    quiet = _quiet_stderr() if _head(path, 4) in (b"II*\x00", b"MM\x00*") else contextlib.nullcontext()
    limit = max_pixels()
    if Image.MAX_IMAGE_PIXELS and 2 * Image.MAX_IMAGE_PIXELS < limit:
        Image.MAX_IMAGE_PIXELS = limit  # our budget (checked below) replaces Pillow's bomb guard
    with warnings.catch_warnings(), quiet:
        # Pillow warns about odd files (and about sizes between its warning and error bomb
        # thresholds, which are allowed): the library never prints, errors are raised instead.
        warnings.simplefilter("ignore")
        try:
            image = Image.open(path)
        except Image.DecompressionBombError as error:
            raise InputError(_bomb_message(path, str(error)), path) from None
        except UnidentifiedImageError:
            raise InputError(_unidentified_message(path), path) from None
        except MemoryError:
            raise InputError("is too large to decode in the available memory", path) from None
        except Exception as error:  # noqa: BLE001 - Pillow's plugins raise all kinds of errors
            if _looks_like_text(_head(path)):
                raise InputError(_unidentified_message(path), path) from None
            detail = str(error) or type(error).__name__
            raise InputError(f"is truncated or corrupt: its header cannot be read ({detail})",
                             path) from None
        try:
            if image.width <= 0 or image.height <= 0:
                raise InputError(f"image has no pixels ({image.width}x{image.height})", path)
            check_pixel_budget(image.width, image.height, path)
            image.load()
            if image.format == "PNG" and _stream_may_end_early(image, path):
                check_png_structure(path, stream=True)
        except InputError:
            image.close()
            raise
        except MemoryError:
            image.close()
            raise InputError("is too large to decode in the available memory", path) from None
        except (OSError, SyntaxError, ValueError, EOFError, zlib.error, struct.error,
                IndexError, TypeError, KeyError) as error:
            image.close()
            detail = str(error) or type(error).__name__
            raise InputError(f"is truncated or corrupt and cannot be decoded ({detail})",
                             path) from None
        except BaseException:
            image.close()
            raise
    return _upright(image)


def _upright(image):
    """``image`` turned as its EXIF orientation tag says (a camera's rotated JPEG), else itself."""
    try:
        orientation = image.getexif().get(0x0112, 1)
    except Exception:  # noqa: BLE001 - a damaged EXIF block: keep the pixels as stored
        return image
    if orientation in (None, 1):
        return image
    from PIL import ImageOps

    turned = ImageOps.exif_transpose(image)
    if turned is not image:
        image.close()
    return turned


def _stream_may_end_early(image, path: Path) -> bool:
    """Whether a PNG Pillow has decoded could have come from a zlib stream that ended early.
    Pillow writes rows in order and only whole rows, leaving the rest zero, so a last row with
    any non-zero sample proves the stream reached it; an interlaced PNG, or a last row of zeros,
    needs the full inflate check of :func:`check_png_structure`."""
    head = _head(path, 29)
    if len(head) < 29 or head[28] != 0:  # IHDR's interlace method: Adam7
        return True
    last = image.crop((0, image.height - 1, image.width, image.height))
    try:
        return not np.asarray(last).any()
    finally:
        last.close()


def _scaled(data: np.ndarray, top: int) -> np.ndarray:
    """Integer samples 0..top -> float32 0..1 in one pass (division: exactly 1.0 at top)."""
    return np.divide(data, np.float32(top), dtype=np.float32)


def _luminance(rgb: np.ndarray) -> np.ndarray:
    r, g, b = LUMA_WEIGHTS
    out = rgb[..., 0].astype(np.float32) * np.float32(r)
    out += rgb[..., 1].astype(np.float32) * np.float32(g)
    out += rgb[..., 2].astype(np.float32) * np.float32(b)
    return out


def _png_ihdr(path: Path) -> tuple[int, int, int, int] | None:
    """(width, height, bit depth, colour type) from a PNG's IHDR, or None if not a PNG."""
    with open(path, "rb") as handle:
        head = handle.read(26)
    if len(head) == 26 and head[:8] == PNG_SIGNATURE and head[12:16] == b"IHDR":
        width, height, depth, colour = struct.unpack(">IIBB", head[16:26])
        return width, height, depth, colour
    return None


def _pillow_array(image) -> np.ndarray:
    """The pixels of a loaded Pillow image as (H, W) or (H, W, C) numpy data, keeping depth."""
    mode = image.mode
    if mode in ("1", "L", "I", "F", "LA", "RGB", "RGBA"):
        return np.asarray(image)
    if mode.startswith("I;16"):
        return np.asarray(image).astype(np.uint16, copy=False)
    if mode == "La":  # premultiplied: the luminance channel is what we want anyway
        return np.asarray(image.convert("LA"))
    return np.asarray(image.convert("RGBA" if "A" in mode or mode == "P" and
                                    "transparency" in image.info else "RGB"))


def _tiff_array(path: Path) -> np.ndarray | None:
    """Read a TIFF's first page with tifffile (float16/64, 16-bit RGB: beyond Pillow), or None
    if tifffile cannot read it (the Pillow path then reports the problem)."""
    try:
        import tifffile
    except ImportError:  # pragma: no cover - tifffile comes with scikit-image
        return None
    logger = logging.getLogger("tifffile")  # it logs format complaints; the library never prints
    level = logger.level
    logger.setLevel(logging.CRITICAL + 1)
    try:
        with tifffile.TiffFile(path) as tiff:
            page = tiff.pages[0]
            axes = page.axes
            width = int(getattr(page, "imagewidth", 0)) or 1
            length = int(getattr(page, "imagelength", 0)) or 1
            check_pixel_budget(width, length, path)
            data = page.asarray()
    except InputError:
        raise
    except Exception:  # noqa: BLE001 - any failure: let Pillow try and explain
        return None
    finally:
        logger.setLevel(level)
    if axes.startswith("S") and data.ndim == 3:
        data = np.moveaxis(data, 0, -1)
    data = np.squeeze(data)
    if data.ndim == 3 and data.shape[-1] > 4:
        data = data[..., :4]
    return data if data.ndim in (2, 3) and data.size else None


# --------------------------------------------------------------------------------------------
# OpenEXR (the OpenEXR binding from PyPI, imported only when an EXR is read or written)

EXR_MAGIC = b"\x76\x2f\x31\x01"


def is_exr(path: str | Path) -> bool:
    """Whether ``path`` starts with the OpenEXR magic number."""
    return _head(Path(path), 4) == EXR_MAGIC


@contextlib.contextmanager
def _quiet_fds() -> Iterator[None]:
    """Silence file descriptors 1 and 2 for the duration: OpenEXR prints its complaints there
    from C++ (bumptool reports the problem itself, as one line)."""
    with contextlib.ExitStack() as stack:
        try:
            sys.stdout.flush()
            saved = os.dup(1)
        except (OSError, ValueError, AttributeError):
            saved = None
        if saved is not None:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, 1)
            os.close(devnull)

            def restore() -> None:
                os.dup2(saved, 1)
                os.close(saved)

            stack.callback(restore)
        stack.enter_context(_quiet_stderr())
        yield


def read_exr(path: str | Path) -> np.ndarray:
    """The pixels of an OpenEXR file's first part: (H, W) for one channel (``Y``, or the only
    one), else (H, W, 3|4) from ``R``, ``G``, ``B`` (and ``A``); half floats become float32
    (exactly), float32 is kept bit for bit, UINT stays uint32. The size is checked against
    :func:`max_pixels` from the header before any pixel is decoded; an unreadable, truncated or
    corrupt file, or one without usable channels, is an InputError naming it."""
    path = check_input_file(path)
    try:
        import OpenEXR
    except ImportError:  # pragma: no cover - a dependency
        raise InputError("is an OpenEXR file, and the OpenEXR package is not installed "
                         "(pip install OpenEXR)", path) from None
    try:
        with _quiet_fds():
            header = OpenEXR.File(str(path), header_only=True).header()
    except Exception as error:  # noqa: BLE001 - the binding raises RuntimeError, ValueError, ...
        raise InputError(f"is truncated or corrupt: OpenEXR cannot read its header ({error})", path) from None
    try:
        (x0, y0), (x1, y1) = (tuple(int(v) for v in corner) for corner in header["dataWindow"])
    except (KeyError, TypeError, ValueError):
        raise InputError("is corrupt: its OpenEXR header has no usable dataWindow", path) from None
    width, height = x1 - x0 + 1, y1 - y0 + 1
    if width <= 0 or height <= 0:
        raise InputError(f"image has no pixels ({width}x{height})", path)
    check_pixel_budget(width, height, path)
    try:
        with _quiet_fds():
            channels = {name: np.asarray(channel.pixels) for name, channel in
                        OpenEXR.File(str(path), separate_channels=True).channels().items()}
    except MemoryError:
        raise InputError("is too large to decode in the available memory", path) from None
    except Exception as error:  # noqa: BLE001
        raise InputError(f"is truncated or corrupt: OpenEXR cannot decode its pixels ({error})", path) from None
    names = set(channels)
    if "Y" in names:
        chosen = ["Y"]
    elif {"R", "G", "B"} <= names:
        chosen = ["R", "G", "B"] + (["A"] if "A" in names else [])
    elif len(names) == 1:
        chosen = list(names)
    else:
        raise InputError(f"has the EXR channels {', '.join(sorted(names)) or 'none'}; bumptool reads Y, "
                         "R/G/B(/A) or a single channel", path)
    planes = [channels[name] for name in chosen]
    if any(plane.shape != (height, width) for plane in planes):
        raise InputError("is corrupt: its EXR channels do not match its dataWindow", path)
    planes = [plane.astype(np.float32) if plane.dtype == np.float16 else plane for plane in planes]
    if len({plane.dtype for plane in planes}) > 1:
        planes = [plane.astype(np.float32) for plane in planes]
    return planes[0] if len(planes) == 1 else np.stack(planes, axis=-1)


def write_exr(path: str | Path, pixels: np.ndarray, comment: str = "") -> Path:
    """Write float32 ``pixels``, (H, W) as channel ``Y`` or (H, W, 3|4) as ``R``, ``G``, ``B``
    (``A``), to the OpenEXR file ``path`` (ZIP compression, lossless), atomically."""
    import OpenEXR

    path = Path(path)
    pixels = np.asarray(pixels, dtype=np.float32)
    if pixels.ndim == 2:
        channels = {"Y": pixels}
    elif pixels.ndim == 3 and pixels.shape[2] in (3, 4):
        channels = {name: np.ascontiguousarray(pixels[..., i]) for i, name in enumerate("RGBA"[: pixels.shape[2]])}
    else:
        raise ValueError(f"write_exr takes (H, W), (H, W, 3) or (H, W, 4) arrays, not {pixels.shape}")
    header: dict[str, Any] = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    if comment:
        header["comments"] = comment
    try:
        with atomic_output(path) as tmp:
            OpenEXR.File(header, channels).write(str(tmp))
    except OSError as error:
        raise OutputError(f"cannot be written ({error.strerror or error})", path) from None
    except RuntimeError as error:
        raise OutputError(f"cannot be written ({error})", path) from None
    return path




def _one_channel(data: np.ndarray, channel: str, path: Path, source: str) -> np.ndarray:
    """The ``channel`` ("r", "g", "b" or "a") of (H, W[, C]) samples; gray counts as r = g = b."""
    channels = 1 if data.ndim == 2 else data.shape[2]
    if channel == "a":
        if channels not in (2, 4):
            raise InputError(f"has no alpha channel (a {source} image); choose --channel "
                             "luminance, r, g or b", path)
        return data[..., -1]
    if channels <= 2:
        return data if data.ndim == 2 else data[..., 0]
    return data[..., "rgb".index(channel)]


def _height_from_array(data: np.ndarray, path: Path, notices: list[str], source: str,
                       channel: str = "luminance") -> np.ndarray:
    """(H, W[, C]) samples of any supported dtype -> (H, W) float32 heights in [0, 1]."""
    if channel != "luminance":
        return _unit(_one_channel(data, channel, path, source), path, notices)
    channels = 1 if data.ndim == 2 else data.shape[2]
    if channels == 2:
        notices.insert(0, f"ignored the alpha channel of the {source} image")
        data = data[..., 0]
    elif channels >= 3:
        rgb = data[..., :3]
        same = np.array_equal(rgb[..., 0], rgb[..., 1]) and np.array_equal(rgb[..., 1], rgb[..., 2])
        how = "all three channels are equal, so this is exact" if same else "Rec. 709 weights"
        alpha = "; alpha ignored" if channels == 4 else ""
        notices.insert(0, f"converted {source} to luminance ({how}){alpha}")
        if not same:
            luma = _luminance(_unit(rgb, path))
            np.clip(luma, 0.0, 1.0, out=luma)  # the weights may sum to 1 + 1 ulp
            return luma
        data = rgb[..., 0]
    return _unit(data, path, notices)


def _unit(data: np.ndarray, path: Path, notices: list[str] | None = None) -> np.ndarray:
    """Samples -> float32 in [0, 1]: integers by their full range, floats checked and kept."""
    kind = data.dtype.kind
    if kind == "b":
        return data.astype(np.float32)
    if kind in "ui":
        if data.dtype.itemsize == 1:
            return _scaled(data, 255)
        if data.dtype == np.uint16:
            return _scaled(data, 65535)
        low, high = int(data.min()), int(data.max())
        if low < 0 or high > 65535:
            raise InputError(
                f"{8 * data.dtype.itemsize}-bit integer image has values {low}..{high}, outside "
                "0..65535; save it as 8/16-bit grayscale or as floats", path)
        return _scaled(data, 65535)
    if kind != "f":
        raise InputError(f"has samples of type {data.dtype}, which bumptool cannot use", path)
    height = np.asarray(data, dtype=np.float32)
    bad = ~np.isfinite(height)
    if bad.any():
        rows, cols = np.nonzero(bad if bad.ndim == 2 else bad.any(axis=-1))
        nans = int(np.isnan(height).sum())
        infs = int(bad.sum()) - nans
        what = " and ".join(
            f"{count} {name}" for count, name in ((nans, "NaN"), (infs, "infinite")) if count
        )
        raise InputError(
            f"float height map contains {what} value(s) (first at row {int(rows[0])}, "
            f"column {int(cols[0])}); heights must be finite numbers", path)
    low, high = float(height.min()), float(height.max())
    if low < 0.0 or high > 1.0:
        if notices is None:  # colour floats: clip rather than rescale each channel
            return np.clip(height, 0.0, 1.0)
        if high > low:
            height = (height - np.float32(low)) / np.float32(high - low)
            np.clip(height, 0.0, 1.0, out=height)
            notices.append(f"float heights span [{low:g}, {high:g}]; rescaled to [0, 1] "
                           f"(slopes scale by {1.0 / (high - low):g})")
        else:
            height = np.zeros_like(height)
            notices.append(f"float heights are all {low:g}, outside [0, 1]; using 0 (flat)")
    return height


def read_height(path: str | Path, channel: str = "luminance") -> tuple[np.ndarray, list[str]]:
    """Read a height map: returns ``(height, notices)``, height (H, W) float32 in [0, 1].

    ``channel``: "luminance" (the default, below) or one of "r", "g", "b", "a" to take the
    height from that channel alone (a gray image's one channel serves as r, g and b; "a" on an
    image without alpha is an InputError).

    * 8-bit and 16-bit grayscale are divided by 255 / 65535 (exactly 0 and 1 at the ends);
      32-bit integers must hold 16-bit data (0..65535).
    * RGB / RGBA / palette / other colour images are converted to luminance with the Rec. 709
      weights (:data:`LUMA_WEIGHTS`) and alpha is ignored; each such change adds a notice.
    * Float images (e.g. a 32-bit float TIFF): NaN or infinite values are an InputError naming
      the file; values inside [0, 1] are kept as they are, others are rescaled min..max -> 0..1
      with a notice.
    * OpenEXR files are read with the OpenEXR binding (:func:`read_exr`): 32-bit float heights
      in [0, 1] come through bit for bit, half floats exactly.
    * TIFFs are read with tifffile when it can (float16/float64 and 16-bit RGB, which Pillow
      cannot read or reads at 8 bits), everything else with Pillow (see :func:`open_image` for
      the checks and error messages).

    ``notices`` are short human sentences (no file name), e.g. ``"converted RGB to luminance ..."``.
    Bad files raise :class:`~bumptool.errors.InputError`.
    """
    check_choice("channel", channel, HEIGHT_CHANNELS)
    path = Path(path)
    notices: list[str] = []
    data = None
    try:
        path = check_input_file(path)
        if _head(path, 4) in (b"II*\x00", b"MM\x00*"):
            data = _tiff_array(path)
            source = "TIFF"
        elif is_exr(path):
            data = read_exr(path)
            source = "EXR"
        ihdr = _png_ihdr(path)
    except OSError as error:
        raise InputError(f"cannot be read ({error.strerror or error})", path) from None
    if data is None:
        data = read_png_simple(path)  # grayscale PNGs with simple row filters: ISA-L and numpy
        if data is not None:
            source = "L" if data.dtype == np.uint8 else "I;16"
    if data is None:
        image = open_image(path)
        try:
            if getattr(image, "n_frames", 1) > 1:
                notices.append(f"the file has {image.n_frames} frames; using the first")
            source = image.mode
            data = _pillow_array(image)
        finally:
            image.close()
        if ihdr is not None and ihdr[2] == 16 and ihdr[3] in (2, 6):
            notices.append("Pillow reads 16-bit colour PNGs at 8-bit precision; save the height "
                           "map as 16-bit grayscale to keep all 16 bits")
    elif data.ndim == 3:
        source = {2: "gray+alpha", 3: "RGB", 4: "RGBA"}.get(data.shape[2], "") + f" {source}"
        source = source.strip()
    height = _height_from_array(data, path, notices, source, channel)
    return np.ascontiguousarray(height, dtype=np.float32), notices


def read_png16_colour(path: str | Path) -> np.ndarray | None:
    """The samples (H, W, 3|4) uint16 of a 16-bit RGB/RGBA, non-interlaced PNG whose rows use
    the None, Sub or Up filters (what :func:`~bumptool.preprocess.pngwrite.write_png` writes),
    which Pillow reads at 8 bits; None for any other PNG (the caller then reads it with Pillow).
    Checks the chunk CRCs and the pixel limit first (InputError), as :func:`open_image` does."""
    return read_png_simple(path, colours=(2, 6), depths=(16,))


def read_png_simple(
    path: str | Path, colours: tuple[int, ...] = (0,), depths: tuple[int, ...] = (8, 16)
) -> np.ndarray | None:
    """The samples, (H, W) or (H, W, C) uint8/uint16, of a non-interlaced PNG of one of the
    colour types ``colours`` and bit depths ``depths`` whose rows all use the None, Sub or Up
    filters (what :func:`~bumptool.preprocess.pngwrite.write_png` writes), inflated with ISA-L
    when installed (~3x zlib) and unfiltered with numpy: the same samples as Pillow, in a third
    of its time for bumptool's own height maps. None for any other PNG (the caller then reads it with Pillow, which reports
    any damage). Checks the chunk CRCs and the pixel limit first (InputError), as
    :func:`open_image` does; a stream shorter than the header declares gives None too."""
    ihdr = _png_ihdr(Path(path))
    if ihdr is None or ihdr[2] not in depths or ihdr[3] not in colours:
        return None
    width, height = ihdr[0], ihdr[1]
    check_png_structure(path)
    if width * height > max_pixels():
        raise InputError(_bomb_message(Path(path), ""), path)
    with open(path, "rb") as handle:
        data = handle.read()
    if data[28] != 0:  # interlace method
        return None
    pieces, position = [], 8
    while position + 8 <= len(data):
        length, kind = struct.unpack(">I4s", data[position : position + 8])
        if kind == b"IDAT":
            pieces.append(data[position + 8 : position + 8 + length])
        position += 12 + length
    del data
    channels = _PNG_CHANNELS[ihdr[3]]
    sample = ihdr[2] // 8
    stride = width * channels * sample
    inflater: Any = zlib
    errors: tuple[Any, ...] = (zlib.error, ValueError)
    with contextlib.suppress(ImportError):
        from isal import isal_zlib  # ~3x faster inflate than zlib

        inflater, errors = isal_zlib, (*errors, isal_zlib.error)
    try:
        inflate = inflater.decompressobj()
        raw = np.frombuffer(inflate.decompress(b"".join(pieces), height * (stride + 1)), dtype=np.uint8)
        rows = raw.reshape(height, stride + 1)
    except errors:
        return None
    kinds = rows[:, 0]
    if kinds.max() > 2:
        return None
    out = np.array(rows[:, 1:])
    # A loop over rows, each one vectorised (uint8 sums wrap mod 256): 13 ms for 2048 rows of
    # 4096 bytes, where one np.cumsum down the columns takes 260 ms (strided).
    for row in range(height):
        if kinds[row] == 1:  # Sub: a running sum along the row, per byte of a pixel
            pixels = out[row].reshape(width, channels * sample)
            np.cumsum(pixels, axis=0, dtype=np.uint8, out=pixels)
        elif kinds[row] == 2 and row:  # Up
            np.add(out[row], out[row - 1], out=out[row])
    shape = (height, width) if channels == 1 else (height, width, channels)
    if sample == 1:
        return out.reshape(shape)
    return out.view(">u2").reshape(shape).astype(np.uint16)

