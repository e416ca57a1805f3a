"""Tests of the CLI's image writers (mitsuba_algebraic/cli/imagefiles.py), read back by independent
readers: OpenEXR through ``mi.Bitmap`` and libpng through Pillow."""
import zlib

import mitsuba as mi
import numpy as np
import pytest
from PIL import Image

from mitsuba_algebraic import settings
from mitsuba_algebraic.cli import imagefiles


def test_exr_round_trip_through_openexr_is_bit_exact(tmp_path, variant):
    rng = np.random.default_rng(0)
    image = rng.normal(size=(37, 53, 3)).astype(np.float32)
    image[0, 0] = [np.inf, -0.0, 1e-42]  # non-finite and subnormal values survive too
    path = tmp_path / "rgb.exr"
    imagefiles.write_exr(path, image, ["R", "G", "B"])
    bitmap = mi.Bitmap(str(path))
    assert bitmap.pixel_format() == mi.Bitmap.PixelFormat.RGB
    assert bitmap.component_format() == mi.Struct.Type.Float32
    np.testing.assert_array_equal(np.array(bitmap), image)


def test_exr_multichannel_names_are_kept_by_name(tmp_path, variant, monkeypatch):
    """OpenEXR stores channels sorted by name; the reader must map each back by its name (the
    values of 'z.T' stay 'z.T' although it is written first). A name over 31 bytes is written with
    the long-names flag the file layout asks for. Blocks of 4 rows exercise the chunked writer."""
    monkeypatch.setattr(settings, "CLI_EXR_ROWS_PER_WRITE", 4)
    names = ["R", "G", "B", "z.T", "nn.X", "nn.Y", "a_very_long_arbitrary_output_variable.Z"]  # > 31 bytes
    image = np.stack([np.full((9, 5), float(i), dtype=np.float32) for i in range(len(names))], axis=2)
    path = tmp_path / "aov.exr"
    imagefiles.write_exr(path, image, names)
    bitmap = mi.Bitmap(str(path))
    struct = bitmap.struct_()
    read = [struct[i].name for i in range(bitmap.channel_count())]
    pixels = np.array(bitmap)
    assert sorted(read) == sorted(names)
    for c, name in enumerate(read):
        assert np.all(pixels[..., c] == names.index(name)), name


def test_exr_rejects_mismatched_names(tmp_path):
    with pytest.raises(ValueError, match="channel names"):
        imagefiles.write_exr(tmp_path / "x.exr", np.zeros((2, 2, 3)), ["R", "G"])
    with pytest.raises(ValueError, match="channel names"):
        imagefiles.write_exr(tmp_path / "x.exr", np.zeros((2, 2, 2)), ["R", "R"])


@pytest.mark.parametrize("shape", [(31, 17, 3), (8, 9), (1, 1, 1)])
def test_png_round_trip_through_pillow(tmp_path, shape):
    rng = np.random.default_rng(1)
    pixels = rng.integers(0, 256, size=shape, dtype=np.uint8)
    path = tmp_path / "p.png"
    imagefiles.write_png(path, pixels)
    with Image.open(path) as im:
        im.load()
        assert im.mode == ("RGB" if len(shape) == 3 and shape[2] == 3 else "L")
        assert im.info.get("Software") == imagefiles.PREVIEW_MARK.decode()
        expected = pixels[..., 0] if pixels.ndim == 3 and shape[2] == 1 else pixels
        np.testing.assert_array_equal(np.array(im), expected)


def test_preview_mark_tells_our_previews_from_other_files(tmp_path):
    ours, theirs, text = tmp_path / "ours.png", tmp_path / "theirs.png", tmp_path / "notes.png"
    imagefiles.write_png(ours, np.zeros((4, 4, 3), dtype=np.uint8))
    Image.fromarray(np.zeros((4, 4, 3), dtype=np.uint8)).save(theirs)
    text.write_text("not an image")
    assert imagefiles.is_preview(ours)
    assert not imagefiles.is_preview(theirs) and not imagefiles.is_preview(text)
    assert not imagefiles.is_preview(tmp_path / "missing.png")


@pytest.mark.parametrize("size", [0, 1, 1000, 3 * 1000 + 7])
def test_parallel_deflate_is_one_valid_zlib_stream(size, monkeypatch):
    """Pieces of 1000 bytes deflated separately and joined must inflate (zlib, checksum included)
    to the input."""
    monkeypatch.setattr(settings, "CLI_DEFLATE_BLOCK", 1000)
    data = np.random.default_rng(size).integers(0, 8, size=size, dtype=np.uint8).tobytes()
    assert zlib.decompress(imagefiles.deflate(data, 1)) == data
