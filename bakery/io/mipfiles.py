"""File-level front ends of the map tools: `bakery mips` and `bakery height2normal`."""

from __future__ import annotations

import os

import numpy as np

from bakery.bake.mips import MipKind, build_chain
from bakery.conventions import Convention, decode_normal, encode_normal
from bakery.errors import InputError, OptionError, OutputError
from bakery.io.imageio import read_image, write_image, write_mipmapped_exr


def _refuse_existing(paths: list[str], overwrite: bool) -> None:
    for p in paths:
        if os.path.exists(p) and not overwrite:
            raise OutputError(f"{p} exists (use --overwrite to replace it)")


def write_mips(map_path: str, kind: str, outdir: str, *, container: str = "files", normal_variance: bool = False,
               convention: Convention = Convention.GL, padding: int = 16, overwrite: bool = False) -> list[str]:
    """Read a map, build its chain for its kind, write NAME_mip<l> files (l from 0) or NAME_mips.exr."""
    if not os.path.isfile(map_path):
        raise InputError(f"map not found: {map_path}")
    img, attrs = read_image(map_path)
    k = MipKind(kind)
    coverage = None
    if img.shape[2] in (2, 4):  # the last channel is alpha: coverage
        coverage = img[:, :, -1] > 0
        img = img[:, :, :-1]
    if k is MipKind.NORMAL:
        if img.shape[2] != 3:
            raise InputError(f"{map_path}: a normal map needs 3 channels, found {img.shape[2]}")
        n = decode_normal(img, convention)
        length = np.linalg.norm(n, axis=2, keepdims=True)
        data = np.where(length > 0, n / np.where(length > 0, length, 1), [0.0, 0.0, 1.0])
    elif k in (MipKind.HEIGHT, MipKind.BUMP):
        data = img[:, :, :1]
    else:
        data = img[:, :, :3] if img.shape[2] >= 3 else np.repeat(img[:, :, :1], 3, axis=2)
    chain = build_chain(data, coverage, k, padding=padding, normal_variance=normal_variance)
    stem, ext = os.path.splitext(os.path.basename(map_path))
    os.makedirs(outdir, exist_ok=True)

    def encoded(level):
        if k is MipKind.NORMAL:
            rgb = encode_normal(level.data, convention)
            return rgb if level.length is None else np.concatenate([rgb, level.length[:, :, None]], axis=2)
        return level.data[:, :, 0] if level.data.shape[2] == 1 else level.data

    linear = k is not MipKind.COLOR
    if container == "exr":
        path = os.path.join(outdir, f"{stem}_mips.exr")
        _refuse_existing([path], overwrite)
        write_mipmapped_exr(path, [encoded(lv) for lv in chain], bits="float" if k is MipKind.HEIGHT else "half",
                            linear=linear, metadata={"bakery:kind": kind})
        return [path]
    if container != "files":
        raise OptionError(f"--container is files or exr, got {container!r}")
    paths = [os.path.join(outdir, f"{stem}_mip{i}{ext}") for i in range(len(chain))]
    _refuse_existing(paths, overwrite)
    bits = "float" if ext.lower() == ".exr" else (8 if k is MipKind.COLOR else 16)
    for p, lv in zip(paths, chain):
        write_image(p, encoded(lv), bits=bits, linear=linear, dither=k is MipKind.COLOR and bits == 8,
                    metadata={"bakery:kind": kind})
    return paths


def height_file_to_normal(height_path: str, out: str, *, kernel: str = "central", strength: float = 1.0,
                          world_size: float = 1.0, wrap: bool = False, convention: str = "gl",
                          overwrite: bool = False) -> None:
    """`bakery height2normal`: read the first channel of a height image, write a normal map."""
    from bakery.bake.heightmap import Kernel, height_to_normal

    if not os.path.isfile(height_path):
        raise InputError(f"height image not found: {height_path}")
    _refuse_existing([out], overwrite)
    img, _ = read_image(height_path)
    n = height_to_normal(img[:, :, 0], kernel=Kernel(kernel), strength=strength, world_size=world_size, wrap=wrap)
    rgb = encode_normal(n, Convention(convention))
    write_image(out, rgb, bits="half" if out.lower().endswith(".exr") else 16, linear=True,
                metadata={"bakery:kind": "tangent-space normal", "bakery:convention": convention,
                          "bakery:kernel": kernel, "bakery:world_size": world_size, "bakery:strength": strength})
