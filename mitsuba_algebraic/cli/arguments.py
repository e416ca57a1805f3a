"""Argument types and checks shared by the ``mitsuba-algebraic`` commands (:mod:`.cli`,
:mod:`.compare_command`): each parser raises ``argparse.ArgumentTypeError`` naming the bad value
(quoted as a short excerpt) and the accepted range."""
import argparse
import os
import pathlib
import sys
import tempfile

from .. import settings


# ---------------------------------------------------------------------- argument types
def excerpt(text, limit=None):
    """``text`` quoted for an error message, cut to ``settings.CLI_ERROR_EXCERPT`` characters."""
    limit = settings.CLI_ERROR_EXCERPT if limit is None else limit
    text = str(text)
    if len(text) <= limit:
        return repr(text)
    return f"{text[:limit]!r}... ({len(text)} characters)"


def shorten(message, limit=None):
    """An error message (e.g. Mitsuba's, which may quote a whole bad input) cut to
    ``settings.CLI_ERROR_MESSAGE`` characters."""
    limit = settings.CLI_ERROR_MESSAGE if limit is None else limit
    message = str(message)
    return message if len(message) <= limit else f"{message[:limit]}... [{len(message) - limit} more characters]"


def parse_resolution(text):
    """``"WxH"`` -> ``(W, H)``: positive ints up to ``settings.CLI_MAX_SIDE`` (``ArgumentTypeError`` otherwise)."""
    parts = text.lower().split("x")
    if len(parts) != 2 or not all(p.strip().isdigit() and len(p.strip()) < 12 for p in parts):
        raise argparse.ArgumentTypeError(f"invalid resolution {excerpt(text)}: expected WIDTHxHEIGHT with "
                                         f"integers in [1, {settings.CLI_MAX_SIDE}], e.g. 320x240")
    size = int(parts[0]), int(parts[1])
    if not all(1 <= n <= settings.CLI_MAX_SIDE for n in size):
        raise argparse.ArgumentTypeError(f"invalid resolution {excerpt(text)}: width and height must be in "
                                         f"[1, {settings.CLI_MAX_SIDE}]")
    return size


def parse_define(text):
    """``"key=value"`` -> ``(key, value)`` for a scene ``$key`` parameter."""
    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or not key.isidentifier():
        raise argparse.ArgumentTypeError(f"invalid define {excerpt(text)}: expected key=value, e.g. -D spp=64")
    return key, value


def parse_spp(text):
    """Samples per pixel: an int in ``[1, settings.CLI_MAX_SPP]``."""
    if not text.isdigit() or not 1 <= int(text) <= settings.CLI_MAX_SPP:
        raise argparse.ArgumentTypeError(f"invalid value {excerpt(text)}: expected an integer in "
                                         f"[1, {settings.CLI_MAX_SPP}]")
    return int(text)


def parse_seed(text):
    """Seed of the first pass: an int in the range of uint32, ``[0, 2^32 - 1]``."""
    if not text.isdigit() or int(text) > 0xFFFFFFFF:
        raise argparse.ArgumentTypeError(f"invalid value {excerpt(text)}: expected an integer in "
                                         f"[0, {0xFFFFFFFF}] (a uint32)")
    return int(text)


def supported_variants():
    """The installed Mitsuba variants the plugins run on: the JIT ones (``llvm_*``, ``cuda_*``)."""
    import mitsuba as mi
    return [v for v in mi.variants() if v.startswith(("llvm_", "cuda_"))]


def parse_variant(text):
    """A JIT Mitsuba variant among :func:`supported_variants`."""
    supported = supported_variants()
    if text not in supported:
        import mitsuba as mi
        kind = "unsupported" if text in mi.variants() else "unknown"
        raise argparse.ArgumentTypeError(f"{kind} variant {excerpt(text)}; supported: {', '.join(supported)} "
                                         "(the algebraic shape needs a JIT variant: llvm_* or cuda_*)")
    return text


def existing_file(text):
    path = pathlib.Path(text)
    if not path.is_file():
        raise argparse.ArgumentTypeError(f"scene file {excerpt(text)} does not exist")
    return path


def _suffixed(suffix, what):
    def parse(text):
        path = pathlib.Path(text)
        if path.suffix.lower() != suffix:
            raise argparse.ArgumentTypeError(f"{what} {excerpt(text)} must end in {suffix}")
        return path
    parse.__name__ = f"{suffix[1:]}_path"
    return parse


exr_path = _suffixed(".exr", "output")
png_path = _suffixed(".png", "preview")


def writable_problem(path, kind="file"):
    """Why ``path`` cannot be written as a ``kind`` (``"file"`` or ``"folder"``), or ``None``.

    Nothing is created or truncated: an existing file is opened for appending, a new one is
    probed with a temporary file in the nearest existing folder above it.
    """
    path = pathlib.Path(path)
    if kind == "file" and path.is_dir():
        return f"{path} is a directory"
    if kind == "folder" and path.exists() and not path.is_dir():
        return f"{path} exists and is not a directory"
    if kind == "file" and path.exists():
        if not path.is_file():
            return f"{path} exists and is not a regular file"
        try:
            with open(path, "ab"):
                pass
        except OSError as error:
            return f"{path} is not writable ({error.strerror})"
        return None
    folder = path if kind == "folder" else path.parent
    folder = pathlib.Path(os.path.abspath(folder))
    while not folder.exists():
        folder = folder.parent
    if not folder.is_dir():
        return f"{folder} (above {path}) is not a directory"
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".mitsuba-algebraic-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as error:
        return f"cannot create files in {folder} ({error.strerror})"
    return None


def same_file(a, b):
    try:
        return a.resolve() == b.resolve() or (a.exists() and b.exists() and os.path.samefile(a, b))
    except OSError:
        return False



def use_variant(variant, command):
    """Set the Mitsuba ``variant`` and register the plugins for it.

    Returns ``True``, or prints an error naming ``command`` and returns ``False`` if the variant
    cannot be used on this machine (e.g. a CUDA variant without a GPU).
    """
    import mitsuba as mi
    try:
        mi.set_variant(variant)
    except (ImportError, AttributeError, RuntimeError) as error:
        print(f"mitsuba-algebraic {command}: error: variant {variant!r} is not usable here: "
              f"{shorten(error)}", file=sys.stderr)
        return False
    import mitsuba_algebraic
    mitsuba_algebraic.register()
    return True
