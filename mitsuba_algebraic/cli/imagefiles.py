"""Fast image files for the command line: float32 OpenEXR (uncompressed) and an 8-bit sRGB PNG preview.

Mitsuba's ``Bitmap.write`` compresses OpenEXR with PIZ (about 1 s for a 1080p RGB frame on two
cores) and PNG at zlib level 5. The CLI writes the render once and a user re-reads it at most a
few times, so :func:`write_exr` stores the scanlines uncompressed (a plain byte copy,
``settings.CLI_EXR_ROWS_PER_WRITE`` rows at a time so no second full-size buffer is needed) and
:func:`write_png` deflates unfiltered rows at ``settings.CLI_PNG_ZLIB_LEVEL`` on all cores
(:func:`deflate`). Both are read by
OpenEXR / libpng (``mi.Bitmap``), Pillow and every other reader; the layouts follow the
OpenEXR file-layout document (single part, scanline, NO_COMPRESSION, one line per chunk) and the
PNG specification (RFC 2083).

The PNG carries a ``Software`` text chunk (:data:`PREVIEW_MARK`) so that the CLI can tell its own
previews, which it may overwrite, from unrelated files (:func:`is_preview`).
"""
import concurrent.futures
import os
import struct
import zlib

import numpy as np

from .. import settings

#: Text stored in the PNG ``tEXt`` chunk ``Software`` of every preview this package writes.
PREVIEW_MARK = b"mitsuba-algebraic preview"

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_EXR_FLOAT = 2  # OpenEXR pixel type FLOAT (32 bit)
_EXR_LONG_NAMES = 0x400  # version flag: attribute or channel names longer than 31 bytes


def _attribute(name, kind, payload):
    return name.encode() + b"\0" + kind.encode() + b"\0" + struct.pack("<i", len(payload)) + payload


def _exr_header(width, height, names):
    chlist = b"".join(n.encode() + b"\0" + struct.pack("<iB3xii", _EXR_FLOAT, 0, 1, 1) for n in names) + b"\0"
    window = struct.pack("<iiii", 0, 0, width - 1, height - 1)
    version = 2 | (_EXR_LONG_NAMES if max(len(n.encode()) for n in names) > 31 else 0)
    return (struct.pack("<ii", 20000630, version)  # magic number, version 2, single-part scanline
            + _attribute("channels", "chlist", chlist)
            + _attribute("compression", "compression", b"\0")  # NO_COMPRESSION
            + _attribute("dataWindow", "box2i", window)
            + _attribute("displayWindow", "box2i", window)
            + _attribute("lineOrder", "lineOrder", b"\0")  # INCREASING_Y
            + _attribute("pixelAspectRatio", "float", struct.pack("<f", 1.0))
            + _attribute("screenWindowCenter", "v2f", struct.pack("<ff", 0.0, 0.0))
            + _attribute("screenWindowWidth", "float", struct.pack("<f", 1.0))
            + b"\0")


def write_exr(path, image, names):
    """Write an ``(H, W, C)`` image as an uncompressed float32 OpenEXR file.

    Parameters
    ----------
    path : str or pathlib.Path
    image : numpy.ndarray
        ``(H, W, C)`` or ``(H, W)``, converted to float32.
    names : sequence of str
        One channel name per channel (e.g. ``R, G, B`` or AOV names such as ``depth.T``);
        OpenEXR stores channels sorted by name, readers map them back by name.

    Raises
    ------
    ValueError
        If the names do not match the channels, repeat, or are empty.
    """
    image = np.asarray(image, dtype=np.float32)
    if image.ndim == 2:
        image = image[..., None]
    height, width, channels = image.shape
    names = [str(n) for n in names]
    if len(names) != channels or len(set(names)) != channels or not all(names):
        raise ValueError(f"write_exr: need {channels} distinct non-empty channel names, got {names!r}")
    order = sorted(range(channels), key=lambda c: names[c].encode())
    header = _exr_header(width, height, [names[c] for c in order])
    line_bytes = width * channels * 4
    first = len(header) + 8 * height
    offsets = first + np.arange(height, dtype=np.uint64) * np.uint64(8 + line_bytes)
    rows = settings.CLI_EXR_ROWS_PER_WRITE
    with open(path, "wb") as fh:
        fh.write(header)
        fh.write(offsets.astype("<u8").tobytes())
        for y0 in range(0, height, rows):
            block = image[y0:y0 + rows][:, :, order]  # (h, W, C) in file channel order
            h = block.shape[0]
            chunk = np.empty((h, 2 + width * channels), dtype="<u4")
            chunk[:, 0] = np.arange(y0, y0 + h, dtype=np.uint32)  # y of the line
            chunk[:, 1] = line_bytes
            chunk[:, 2:] = np.ascontiguousarray(block.transpose(0, 2, 1)).reshape(h, -1).view("<u4")
            fh.write(chunk.tobytes())


def deflate(data, level):
    """zlib stream of ``data`` compressed on all cores, as pigz does: the data is cut into
    ``settings.CLI_DEFLATE_BLOCK``-byte pieces, each deflated raw in a thread (zlib releases the
    GIL) and ended with a sync flush so the pieces concatenate into one stream; the zlib header
    and the Adler-32 of the whole data frame them."""
    block = settings.CLI_DEFLATE_BLOCK
    pieces = [data[i:i + block] for i in range(0, len(data), block)] or [b""]

    def raw(index):
        packer = zlib.compressobj(level, zlib.DEFLATED, -15)
        last = index == len(pieces) - 1
        return packer.compress(pieces[index]) + packer.flush(zlib.Z_FINISH if last else zlib.Z_SYNC_FLUSH)

    with concurrent.futures.ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        body = b"".join(pool.map(raw, range(len(pieces))))
    return b"\x78\x01" + body + struct.pack(">I", zlib.adler32(data) & 0xFFFFFFFF)


def _png_chunk(kind, data):
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def write_png(path, pixels):
    """Write ``(H, W, 3)`` (RGB) or ``(H, W)`` / ``(H, W, 1)`` (grey) uint8 pixels as a PNG preview.

    Rows are stored unfiltered and deflated at ``settings.CLI_PNG_ZLIB_LEVEL``; the file carries
    :data:`PREVIEW_MARK` as its ``Software`` text.
    """
    pixels = np.asarray(pixels)
    if pixels.dtype != np.uint8:
        raise ValueError(f"write_png: pixels must be uint8, got {pixels.dtype}")
    if pixels.ndim == 3 and pixels.shape[2] == 1:
        pixels = pixels[..., 0]
    if pixels.ndim not in (2, 3) or (pixels.ndim == 3 and pixels.shape[2] != 3):
        raise ValueError(f"write_png: expected (H, W, 3) or (H, W) pixels, got shape {pixels.shape}")
    height, width = pixels.shape[:2]
    colour = 2 if pixels.ndim == 3 else 0  # truecolour / greyscale
    rows = np.empty((height, 1 + pixels[0].size), dtype=np.uint8)
    rows[:, 0] = 0  # filter type None
    rows[:, 1:] = pixels.reshape(height, -1)
    data = (_PNG_SIGNATURE
            + _png_chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, colour, 0, 0, 0))
            + _png_chunk(b"tEXt", b"Software\0" + PREVIEW_MARK)
            + _png_chunk(b"IDAT", deflate(rows.tobytes(), settings.CLI_PNG_ZLIB_LEVEL))
            + _png_chunk(b"IEND", b""))
    with open(path, "wb") as fh:
        fh.write(data)


def is_preview(path):
    """Whether ``path`` is a PNG written by :func:`write_png` (its ``Software`` text is :data:`PREVIEW_MARK`)."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(settings.CLI_PREVIEW_SNIFF_BYTES)
    except OSError:
        return False
    return head.startswith(_PNG_SIGNATURE) and (b"tEXtSoftware\0" + PREVIEW_MARK) in head
