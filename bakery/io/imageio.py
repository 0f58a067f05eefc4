"""Image files through OpenImageIO, written atomically (temporary file, then rename).

Contract: images come in as float32 (H, W, C) arrays, row 0 at the top of the image.
Normal maps are tagged linear; PNG 8-bit output is dithered deterministically.
"""

from __future__ import annotations

import contextlib
import enum
import os
import tempfile

import numpy as np

from bakery.errors import OutputError


class Format(enum.Enum):
    """Normal-map file format."""

    PNG16 = "png16"
    PNG8 = "png8"
    EXR = "exr"

    @property
    def suffix(self) -> str:
        return ".exr" if self is Format.EXR else ".png"


def _dither_noise(shape: tuple[int, ...]) -> np.ndarray:
    """Deterministic uniform [0, 1) noise of a given shape (same image, same noise)."""
    rng = np.random.default_rng(0x62616B65)  # fixed seed: outputs are byte-identical run to run
    return rng.random(shape, dtype=np.float32)


def quantize(image: np.ndarray, bits: int, *, dither: bool = False) -> np.ndarray:
    """Float [0, 1] to uint8 / uint16 codes; dithered (8-bit) adds uniform noise before floor."""
    top = (1 << bits) - 1
    image = np.asarray(image)
    noise = _dither_noise(image.shape) if dither else None
    out = np.empty(image.shape, np.uint8 if bits == 8 else np.uint16)
    # a band of rows at a time: the float temporaries stay small (in cache, no fresh pages)
    step = max(1, (1 << 16) // max(1, image[:1].size))
    for r in range(0, len(image), step):
        x = np.clip(image[r:r + step], 0.0, 1.0, dtype=np.float32)
        x *= top
        if dither:
            x += noise[r:r + step]
            np.floor(x, out=x)
            np.minimum(x, top, out=x)
        else:
            np.rint(x, out=x)
        out[r:r + step] = x
    return out


@contextlib.contextmanager
def _atomic(path: str, suffix: str):
    """A temporary file beside `path` (same suffix, so OpenImageIO picks the format), renamed
    over `path` with the usual permissions when the block succeeds, removed when it fails."""
    directory = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".", suffix=suffix, dir=directory)
    os.close(fd)
    try:
        yield tmp
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_image(
    path: str | os.PathLike,
    image: np.ndarray,
    *,
    bits: int | str = 16,
    linear: bool = True,
    dither: bool = False,
    metadata: dict | None = None,
) -> None:
    """Write an image atomically.

    Parameters
    ----------
    path : target file; the format follows the suffix (.png, .exr, .tif)
    image : (H, W) or (H, W, C) float32 in [0, 1] (PNG/TIFF) or any finite value (EXR)
    bits : 8 or 16 for PNG/TIFF; "half" or "float" for EXR
    linear : tag the data as linear (normal maps, heights) rather than sRGB
    metadata : extra string/number attributes stored in the file's header
    """
    import OpenImageIO as oiio

    path = os.fspath(path)
    img = np.asarray(image)
    if not np.isfinite(img).all():
        raise OutputError(f"refusing to write {path}: image holds NaN or Inf")
    if img.ndim == 2:
        img = img[:, :, None]
    h, w, c = img.shape
    suffix = os.path.splitext(path)[1].lower()
    if suffix == ".exr":
        data = np.ascontiguousarray(img, dtype=np.float32)
        fmt = oiio.HALF if bits == "half" else oiio.FLOAT
    else:
        b = 16 if bits not in (8, "8") else 8
        data = quantize(img, b, dither=dither)
        fmt = oiio.UINT8 if b == 8 else oiio.UINT16
    spec = oiio.ImageSpec(w, h, c, fmt)
    spec.attribute("oiio:ColorSpace", "lin_rec709" if linear else "srgb_rec709_scene")
    spec.attribute("Software", "bakery")
    spec.attribute("DateTime", "")  # no timestamp: same inputs, byte-identical files
    if suffix == ".exr":
        # zlib level 1: a quarter faster than the default level for 6 % larger files (measured
        # by samples/bench_mapset.py, as the PNGs' level below)
        spec.attribute("compression", "zip:1")
    if suffix == ".png":
        # zlib level 1 with the SUB filter: about 4x faster than the default level 6 on
        # normal maps, for files about 1.5x larger
        spec.attribute("png:compressionLevel", 1)
        spec.attribute("png:filter", 16)
    for key, value in (metadata or {}).items():
        # PNG text chunks hold strings only; EXR and TIFF keep numbers typed
        typed = isinstance(value, (int, float)) and suffix != ".png"
        spec.attribute(str(key), value if typed else repr(value) if isinstance(value, float) else str(value))
    with _atomic(path, suffix) as tmp:
        out = oiio.ImageOutput.create(tmp)
        if out is None or not out.open(tmp, spec):
            raise OutputError(f"cannot write {path}: {oiio.geterror() or 'unknown OpenImageIO error'}")
        ok = out.write_image(data)
        err = out.geterror()
        out.close()
        if not ok:
            raise OutputError(f"cannot write {path}: {err}")


def read_image(path: str | os.PathLike) -> tuple[np.ndarray, dict]:
    """Read an image as float32 (H, W, C) (integer formats scaled to [0, 1]) and its attributes."""
    data, attrs, _ = _read(path)
    return data, attrs


def read_radiance(path: str | os.PathLike) -> np.ndarray:
    """An image as linear RGB float32 (H, W, 3): a float format (OpenEXR, Radiance HDR, float
    TIFF) as it is, an integer one (PNG, JPEG, 8- and 16-bit TIFF) decoded from sRGB."""
    from bakery.bake.mips import srgb_to_linear

    data, _, floating = _read(path)
    rgb = data[:, :, :3] if data.shape[2] >= 3 else np.repeat(data[:, :, :1], 3, axis=2)
    return rgb if floating else srgb_to_linear(rgb).astype(np.float32)


def _read(path: str | os.PathLike) -> tuple[np.ndarray, dict, bool]:
    """(float32 (H, W, C) pixels, attributes, whether the file's pixels are floating point)."""
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(os.fspath(path))
    if inp is None:
        from bakery.errors import InputError

        raise InputError(f"cannot read image {path}: {oiio.geterror()}")
    try:
        spec = inp.spec()
        data = inp.read_image(oiio.FLOAT)
        attrs = {a.name: a.value for a in spec.extra_attribs}
        floating = spec.format.basetype in (oiio.HALF, oiio.FLOAT, oiio.DOUBLE)
    finally:
        inp.close()
    return np.asarray(data, dtype=np.float32).reshape(spec.height, spec.width, spec.nchannels), attrs, floating


def write_mipmapped_exr(path: str | os.PathLike, levels: list[np.ndarray], *, bits: str = "half", linear: bool = True,
                        metadata: dict | None = None) -> None:
    """One tiled OpenEXR holding every level (level 0 first, sizes as the chain made them),
    written atomically."""
    import OpenImageIO as oiio

    path = os.fspath(path)
    with _atomic(path, ".exr") as tmp:
        out = oiio.ImageOutput.create(tmp)
        if out is None or not out.supports("mipmap"):
            raise OutputError(f"cannot write mipmapped {path}: {oiio.geterror()}")
        for i, img in enumerate(levels):
            data = np.asarray(img, dtype=np.float32)
            if data.ndim == 2:
                data = data[:, :, None]
            if not np.isfinite(data).all():
                raise OutputError(f"refusing to write {path}: level {i} holds NaN or Inf")
            h, w, c = data.shape
            spec = oiio.ImageSpec(w, h, c, oiio.HALF if bits == "half" else oiio.FLOAT)
            spec.tile_width = spec.tile_height = 64
            spec.attribute("compression", "zip")
            spec.attribute("textureformat", "Plain Texture")  # tells the EXR writer to keep MIP levels
            spec.attribute("openexr:levelmode", 1)  # MIPMAP_LEVELS
            spec.attribute("openexr:roundingmode", 0)  # level sizes floor(n / 2), as the chain
            spec.attribute("oiio:ColorSpace", "lin_rec709" if linear else "srgb_rec709_scene")
            spec.attribute("DateTime", "")
            for key, value in (metadata or {}).items():
                spec.attribute(str(key), value if isinstance(value, (int, float)) else str(value))
            mode = "create" if i == 0 else "appendmiplevel"
            if not out.open(tmp, spec, mode):
                raise OutputError(f"cannot write {path}: {out.geterror()}")
            if not out.write_image(np.ascontiguousarray(data)):
                raise OutputError(f"cannot write {path}: {out.geterror()}")
        out.close()


def read_mip_levels(path: str | os.PathLike) -> list[np.ndarray]:
    """Every MIP level of a (mipmapped) image as float32 (h, w, C) arrays."""
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(os.fspath(path))
    if inp is None:
        from bakery.errors import InputError

        raise InputError(f"cannot read image {path}: {oiio.geterror()}")
    levels = []
    try:
        lvl = 0
        while inp.seek_subimage(0, lvl):
            spec = inp.spec()
            levels.append(np.asarray(inp.read_image(oiio.FLOAT), np.float32).reshape(spec.height, spec.width, spec.nchannels))
            lvl += 1
    finally:
        inp.close()
    return levels
