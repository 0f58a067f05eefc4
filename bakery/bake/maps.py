"""The map kinds a bake writes, as a table: each kind says what it samples, how its samples,
supersamples and mip levels are averaged, whether it is padded, and how it is filed (name, bit
depth, colour space, metadata). The bake loop and the writer loop over the requested kinds.

A kind samples one *channel*: a per-texel quantity the bake loop accumulates from the samples'
hits (several kinds may share one: height and bump both read the height channel).
"""

from __future__ import annotations

import dataclasses
import enum
from typing import Callable

import numpy as np

from bakery.bake import samplers
from bakery.bake.mips import MipKind, linear_to_srgb
from bakery.config import BakeOptions, MapKind
from bakery.conventions import FLAT_NORMAL, Convention, encode_normal
from bakery.io.imageio import Format


class Average(enum.Enum):
    """How a channel's samples (supersamples, and every sample of a texel) become one value."""

    VECTOR = "vector"  # unit vectors summed, then renormalized
    MEAN = "mean"  # arithmetic mean (colour: in linear light, as the channel holds it)
    MAJORITY = "majority"  # the value most of the texel's samples hold (labels: never a blend)


@dataclasses.dataclass(frozen=True)
class Channel:
    """A per-texel quantity of the bake loop.

    width : components per texel.
    average : how the samples of a texel are combined (over the samples that hit, or over all
        of them with every_sample).
    empty : the value of a texel none of whose samples hit (before padding).
    padded : filled outward from the charts (and into chart texels without a hit).
    sample : its sampler (samplers.py): (samples, ctx, counts) -> (width, n) values.
    needs_tangents : needs the low's MikkTSpace frames.
    every_sample : sampled and averaged over every sample of the texel, hit or not (diagnostics
        of the rays), from samplers.EverySample instead of the hits.
    occlusion : casts rays of its own from the hits (needs the occluders' scene).
    seeded : needs each sample's index (its rays are seeded from it).
    """

    name: str
    width: int
    average: Average
    empty: tuple
    sample: Callable
    padded: bool = True
    needs_tangents: bool = False
    every_sample: bool = False
    occlusion: bool = False
    seeded: bool = False


CHANNELS = {c.name: c for c in (
    Channel("normal", 3, Average.VECTOR, tuple(FLAT_NORMAL), samplers.sample_normal, needs_tangents=True),  # tangent space
    Channel("height", 1, Average.MEAN, (0.0,), samplers.sample_height),  # along the low normal, mesh units
    Channel("color", 3, Average.MEAN, (0.0, 0.0, 0.0), samplers.sample_color),  # linear light
    # the high's normal, mesh coordinates
    Channel("object_normal", 3, Average.VECTOR, (0.0, 0.0, 0.0), samplers.sample_object_normal),
    Channel("distance", 1, Average.MEAN, (0.0,), samplers.sample_distance, padded=False),  # along the ray
    # (1, missed, back-face hit, UV overlap) per sample: coverage and the fractions of each
    Channel("misses", 4, Average.MEAN, (0.0, 0.0, 0.0, 0.0), samplers.sample_misses, padded=False,
            every_sample=True),
    # the cosine-weighted open fraction of the hemisphere at the hit, 1 = open
    Channel("ao", 1, Average.MEAN, (1.0,), samplers.sample_ao, occlusion=True, seeded=True),
    # irradiance from the bake's lights, shadowed, in the units of their intensity
    Channel("light", 1, Average.MEAN, (0.0,), samplers.sample_light, occlusion=True, seeded=True),
    # mean distance rays travel inside the high, / ao_distance: 0 thin, 1 thick
    Channel("thickness", 1, Average.MEAN, (0.0,), samplers.sample_thickness, occlusion=True, seeded=True),
    # the mean unoccluded direction of the AO rays, tangent space (the same rays as ao)
    Channel("bent_normal", 3, Average.VECTOR, tuple(FLAT_NORMAL), samplers.sample_bent_normal, needs_tangents=True,
            occlusion=True, seeded=True),
    Channel("curvature", 1, Average.MEAN, (0.0,), samplers.sample_curvature),  # mean curvature H, 1/mesh units
    Channel("position", 3, Average.MEAN, (0.0, 0.0, 0.0), samplers.sample_position),  # the hit, mesh units
    Channel("id", 1, Average.MAJORITY, (-1.0,), samplers.sample_id),  # an index into the report's id table
    # 1 for a sample that hit: averaged, the fraction of the texel's samples that did
    Channel("opacity", 1, Average.MEAN, (0.0,), samplers.sample_opacity, padded=False, every_sample=True),
    Channel("roughness", 1, Average.MEAN, (0.0,), samplers.sample_roughness),  # the high's material's
    Channel("metallic", 1, Average.MEAN, (0.0,), samplers.sample_metallic),
    Channel("emissive", 3, Average.MEAN, (0.0, 0.0, 0.0), samplers.sample_emissive),  # linear light
)}


def _format_bits(options: BakeOptions):
    """The bit depth --format sets for the maps that follow it (normals, AO, thickness)."""
    return "half" if options.format is Format.EXR else 8 if options.format is Format.PNG8 else 16


def _format_dither(options: BakeOptions) -> bool:
    """8-bit PNGs of the maps that follow --format are dithered."""
    return options.format is Format.PNG8


@dataclasses.dataclass(frozen=True)
class MapSpec:
    """How one kind of map is made from its channel and filed.

    channel : the channel it reads.
    stem : the file name without suffix; suffix : the file suffix for the options.
    bits : bit depth for the options (8, 16, "half", "float").
    linear : tagged linear (else sRGB).
    dither : 8-bit output dithered.
    mip : how its mip levels are averaged (None: no mip chain).
    prepare : channel image -> what the mip chain is built from (the chain's own encoding:
        unit vectors for normals, sRGB for colour), given the report and the options.
    finish : a prepared level (data, length or None) -> the pixels written.
    metadata : file attributes, given the report and the options.
    """

    kind: MapKind
    channel: str
    stem: str
    suffix: Callable[[BakeOptions], str]
    bits: Callable[[BakeOptions], object]
    linear: bool
    dither: Callable[[BakeOptions], bool]
    mip: MipKind | None
    prepare: Callable[[np.ndarray, dict, BakeOptions], np.ndarray]
    finish: Callable[[np.ndarray, np.ndarray | None, BakeOptions], np.ndarray]
    metadata: Callable[[dict, BakeOptions], dict]
    file_stem: str | None = None  # the file's name when it is not the stem (two files of one map)
    painter: str | None = None  # Substance 3D Painter's mesh-map slot (--names painter)

    def file_name(self, options: BakeOptions) -> str:
        """The file's name: stem + suffix, or with --names painter TEXTURESET_slot + suffix (the
        texture set: --name, else Painter's DefaultMaterial)."""
        if options.names == "painter":
            return f"{options.name or 'DefaultMaterial'}_{self.painter or self.file_stem or self.stem}" \
                   f"{self.suffix(options)}"
        return (self.file_stem or self.stem) + self.suffix(options)

    def encode(self, image: np.ndarray, report: dict, options: BakeOptions) -> np.ndarray:
        """The level-0 file pixels of a channel image."""
        return self.finish(self.prepare(image, report, options), None, options)


def _same(image, report, options):
    return image


def _plain(data, length, options):
    return data[:, :, 0] if data.ndim == 3 and data.shape[2] == 1 else data


def _normal_pixels(data, length, options):
    """Unit vectors -> 0.5 n + 0.5 in the options' green convention (alpha = length with variance)."""
    rgb = encode_normal(data, options.convention)
    if length is not None:
        return np.concatenate([rgb, length[:, :, None].astype(np.float32)], axis=2)
    return rgb


def _object_normal_pixels(data, length, options):
    """Unit vectors in mesh coordinates -> 0.5 n + 0.5 (no green convention: there is no frame)."""
    return _normal_pixels(data, length, dataclasses.replace(options, convention=Convention.GL))


# misses.png: charts grey, the fraction of a texel's samples that missed red, on back faces
# blue; texels whose samples more than one low triangle's UVs cover yellow, over the rest
_CHART_GREY, _MISS_RED, _BACK_BLUE = np.array([0.5, 0.5, 0.5]), np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])
_OVERLAP_YELLOW = np.array([1.0, 1.0, 0.0])


def miss_colors(misses: np.ndarray) -> np.ndarray:
    """(H, W, 3) sRGB diagnostics of a misses channel (H, W, 3 or 4): (coverage, missed,
    back-face[, UV overlap])."""
    cov, miss, back = misses[..., 0:1], misses[..., 1:2], misses[..., 2:3]
    rest = np.clip(cov - miss - back, 0.0, 1.0)
    rgb = rest * _CHART_GREY + miss * _MISS_RED + back * _BACK_BLUE
    if misses.shape[-1] > 3:
        over = misses[..., 3:4] > 0
        rgb = np.where(over, _OVERLAP_YELLOW, rgb)
    return rgb.astype(np.float32)


def bump_values(height: np.ndarray, report: dict) -> np.ndarray:
    """Heights normalized to 0..1 with the report's bump offset and scale."""
    b = report["bump"]
    return (height - b["offset"]) / b["scale"]


def _height_meta(report, options):
    h = report["height"]
    return {"bakery:kind": "height", "bakery:units": "mesh", "bakery:min": h["min"], "bakery:max": h["max"]}


def _bump_meta(report, options):
    b = report["bump"]
    return {"bakery:kind": "bump", "bakery:height_offset": b["offset"], "bakery:height_scale": b["scale"],
            "bakery:units": "mesh"}


def _fixed(value):
    """An option-independent table entry."""
    return lambda options: value


def _curvature_png(h, report, options):
    from bakery.bake.curvature import painter_values

    return painter_values(h, report["curvature"]["scale"])


def _curvature_meta(report, options):
    c = report["curvature"]
    return {"bakery:kind": "curvature", "bakery:units": "1/mesh", "bakery:meaning": "mean curvature H = (k1 + k2) / 2, "
            "convex positive", "bakery:curvature_scale": c["scale"],
            "bakery:encoding": "value = 0.5 + 0.5 * H / curvature_scale, clipped"}


def _position_png(p, report, options):
    lo, hi = (np.asarray(x, np.float64) for x in report["position"]["box"])
    span = np.where(hi > lo, hi - lo, 1.0)
    return np.clip((p - lo) / span, 0.0, 1.0).astype(np.float32)


def _position_meta(report, options):
    lo, hi = report["position"]["box"]
    return {"bakery:kind": "position", "bakery:units": "mesh", "bakery:box_min": ",".join(f"{x!r}" for x in lo),
            "bakery:box_max": ",".join(f"{x!r}" for x in hi),
            "bakery:encoding": "value = (position - box_min) / (box_max - box_min)"}


def id_colors(ids: np.ndarray, report: dict) -> np.ndarray:
    """(H, W, 3) sRGB colours of an id channel (indices into the report's id table; -1 black)."""
    table = np.array([[0.0, 0.0, 0.0]] + [e["color"] for e in report["id"]["table"]], np.float32) / 255.0
    return table[np.asarray(np.rint(ids), np.int64) + 1]


def _scalar_meta(kind):
    return lambda r, o: {"bakery:kind": kind}


# the map kinds' files, in the order they are listed and written
MAP_FILES = (
    MapSpec(MapKind.NORMAL, channel="normal", stem="normal", suffix=lambda o: o.format.suffix, bits=_format_bits,
            linear=True, dither=_format_dither, mip=MipKind.NORMAL, prepare=_same,
            finish=_normal_pixels, painter="normal_base",
            metadata=lambda r, o: {"bakery:kind": "tangent-space normal", "bakery:convention": o.convention.value}),
    MapSpec(MapKind.HEIGHT, channel="height", stem="height", suffix=_fixed(".exr"), bits=_fixed("float"), linear=True,
            dither=_fixed(False), mip=MipKind.HEIGHT, prepare=_same, finish=_plain, metadata=_height_meta,
            painter="height_base"),
    MapSpec(MapKind.BUMP, channel="height", stem="bump", suffix=_fixed(".png"), bits=_fixed(16), linear=True,
            dither=_fixed(False), mip=MipKind.BUMP, prepare=lambda img, r, o: bump_values(img, r), finish=_plain,
            metadata=_bump_meta),
    MapSpec(MapKind.COLOR, channel="color", stem="color", suffix=_fixed(".png"), bits=_fixed(8), linear=False,
            dither=_fixed(True), mip=MipKind.COLOR, prepare=lambda img, r, o: linear_to_srgb(img), finish=_plain,
            metadata=lambda r, o: {"bakery:kind": "color"}),
    MapSpec(MapKind.OBJECT_NORMAL, channel="object_normal", stem="object_normal", suffix=lambda o: o.format.suffix,
            bits=_format_bits, linear=True, dither=_format_dither, mip=MipKind.NORMAL,
            prepare=_same, finish=_object_normal_pixels, painter="world_space_normals",
            metadata=lambda r, o: {"bakery:kind": "object-space normal", "bakery:space": "mesh coordinates"}),
    MapSpec(MapKind.DISTANCE, channel="distance", stem="distance", suffix=_fixed(".exr"), bits=_fixed("float"),
            linear=True, dither=_fixed(False), mip=None, prepare=_same, finish=_plain,
            metadata=lambda r, o: {"bakery:kind": "ray distance", "bakery:units": "mesh", "bakery:misses": "0",
                                   "bakery:meaning": "signed distance from the low point to the hit along the ray"}),
    MapSpec(MapKind.AO, channel="ao", stem="ao", suffix=lambda o: o.format.suffix, painter="ambient_occlusion",
            bits=_format_bits, linear=True, dither=_format_dither, mip=MipKind.HEIGHT, prepare=_same,
            finish=_plain, metadata=lambda r, o: {"bakery:kind": "ambient occlusion", "bakery:rays": o.ao_rays,
                                                  "bakery:distance": r["settings"]["ao_distance_units"]}),
    MapSpec(MapKind.LIGHT, channel="light", stem="light", suffix=_fixed(".exr"), bits=_fixed("float"), linear=True,
            dither=_fixed(False), mip=MipKind.HEIGHT, prepare=_same, finish=_plain,
            metadata=lambda r, o: {"bakery:kind": "light map", "bakery:units": "irradiance, in the lights' intensity "
                                                                               "per mesh unit squared"}),
    MapSpec(MapKind.THICKNESS, channel="thickness", stem="thickness", painter="thickness",
            suffix=lambda o: o.format.suffix, bits=_format_bits, linear=True,
            dither=_format_dither, mip=MipKind.HEIGHT, prepare=_same, finish=_plain,
            metadata=lambda r, o: {"bakery:kind": "thickness", "bakery:rays": o.thickness_rays_resolved,
                                   "bakery:distance": r["settings"]["ao_distance_units"]}),
    MapSpec(MapKind.BENT_NORMAL, channel="bent_normal", stem="bent_normal", suffix=lambda o: o.format.suffix,
            bits=_format_bits, linear=True, dither=_format_dither, mip=MipKind.NORMAL, prepare=_same,
            finish=_normal_pixels, painter="bent_normals_base",
            metadata=lambda r, o: {"bakery:kind": "bent normal", "bakery:convention": o.convention.value,
                                   "bakery:rays": o.ao_rays}),
    MapSpec(MapKind.CURVATURE, channel="curvature", stem="curvature", suffix=_fixed(".exr"), bits=_fixed("float"),
            linear=True, dither=_fixed(False), mip=MipKind.HEIGHT, prepare=_same, finish=_plain,
            painter="curvature_H", metadata=_curvature_meta),
    MapSpec(MapKind.CURVATURE, channel="curvature", stem="curvature_png", file_stem="curvature",
            suffix=_fixed(".png"), bits=_fixed(16), linear=True, dither=_fixed(False), mip=MipKind.HEIGHT,
            prepare=_curvature_png, finish=_plain, painter="curvature", metadata=_curvature_meta),
    MapSpec(MapKind.POSITION, channel="position", stem="position", suffix=_fixed(".exr"), bits=_fixed("float"),
            linear=True, dither=_fixed(False), mip=MipKind.HEIGHT, prepare=_same, finish=_plain,
            painter="position_mesh", metadata=_position_meta),
    MapSpec(MapKind.POSITION, channel="position", stem="position_png", file_stem="position", suffix=_fixed(".png"),
            bits=_fixed(16), linear=True, dither=_fixed(False), mip=MipKind.HEIGHT, prepare=_position_png,
            finish=_plain, painter="position", metadata=_position_meta),
    MapSpec(MapKind.ID, channel="id", stem="id", suffix=_fixed(".png"), bits=_fixed(8), linear=False,
            dither=_fixed(False), mip=MipKind.ID, prepare=lambda img, r, o: id_colors(img, r), finish=_plain,
            painter="id", metadata=lambda r, o: {"bakery:kind": "id", "bakery:id_source": r["id"]["source"]}),
    MapSpec(MapKind.OPACITY, channel="opacity", stem="opacity", suffix=_fixed(".png"), bits=_fixed(8), linear=True,
            dither=_fixed(False), mip=MipKind.HEIGHT, prepare=_same, finish=_plain, painter="opacity_base",
            metadata=lambda r, o: {"bakery:kind": "opacity", "bakery:meaning": "fraction of the texel's samples that "
                                                                              "hit the high"}),
    MapSpec(MapKind.ROUGHNESS, channel="roughness", stem="roughness", suffix=_fixed(".png"), bits=_fixed(8),
            linear=True, dither=_fixed(False), mip=MipKind.HEIGHT, prepare=_same, finish=_plain,
            metadata=_scalar_meta("roughness")),
    MapSpec(MapKind.METALLIC, channel="metallic", stem="metallic", suffix=_fixed(".png"), bits=_fixed(8),
            linear=True, dither=_fixed(False), mip=MipKind.HEIGHT, prepare=_same, finish=_plain,
            metadata=_scalar_meta("metallic")),
    MapSpec(MapKind.EMISSIVE, channel="emissive", stem="emissive", suffix=_fixed(".png"), bits=_fixed(8),
            linear=False, dither=_fixed(True), mip=MipKind.COLOR,
            prepare=lambda img, r, o: linear_to_srgb(np.clip(img, 0.0, 1.0)), finish=_plain,
            metadata=_scalar_meta("emissive")),
    MapSpec(MapKind.MISSES, channel="misses", stem="misses", suffix=_fixed(".png"), bits=_fixed(8), linear=False,
            dither=_fixed(False), mip=None, prepare=lambda img, r, o: miss_colors(img), finish=_plain,
            metadata=lambda r, o: {"bakery:kind": "misses", "bakery:legend": "grey: hit, red: no hit, "
                                                                            "blue: back-face hit, yellow: overlapping UVs, "
                                                                            "black: outside the charts"}),
)


def requested(options: BakeOptions) -> list[MapSpec]:
    """The specs of the files a bake writes, in file order."""
    return [spec for spec in MAP_FILES if spec.kind in options.maps]


def channels_for(options: BakeOptions) -> list[Channel]:
    """The channels the requested maps read, plus height (its range is in every report)."""
    names = {"height"} | {s.channel for s in requested(options)}
    return [c for c in CHANNELS.values() if c.name in names]
