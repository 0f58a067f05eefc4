"""Options of a bake, one frozen dataclass, every field with its unit and default."""

from __future__ import annotations

import dataclasses
import enum
import re

import numpy as np

from bakery.conventions import Convention, parse_distance
from bakery.errors import OptionError
from bakery.io.imageio import Format


class MapKind(enum.Enum):
    """A map a bake can produce."""

    NORMAL = "normal"  # tangent-space normal map
    HEIGHT = "height"  # signed distance along the low normal, mesh units, float EXR
    BUMP = "bump"  # the height normalized to 0..1, 16-bit single-channel PNG, scale/offset recorded
    COLOR = "color"  # the high's appearance (texture, vertex colours or a solid texture), sRGB PNG
    OBJECT_NORMAL = "object_normal"  # the high's normal in the mesh's own coordinates, 0.5 n + 0.5
    MISSES = "misses"  # diagnostics: texels without a hit red, back-face hits blue, charts grey
    DISTANCE = "distance"  # diagnostics: signed distance of each sample's hit along its ray, float EXR
    AO = "ao"  # ambient occlusion at the hit: the cosine-weighted open fraction of the hemisphere
    LIGHT = "light"  # irradiance at the hit from the bake's lights, with shadows, float EXR
    THICKNESS = "thickness"  # mean distance rays travel inside the high, / ao_distance: 0 thin, 1 thick
    BENT_NORMAL = "bent_normal"  # cosine-weighted mean unoccluded direction, tangent space (the AO rays)
    CURVATURE = "curvature"  # the high's mean curvature H, 1/mesh units (EXR) and a painter's map (PNG)
    POSITION = "position"  # the hit in the high's coordinates (EXR) and normalized to its box (PNG)
    ID = "id"  # one flat colour per material, part or vertex colour of the high
    OPACITY = "opacity"  # the fraction of a texel's samples that hit the high
    ROUGHNESS = "roughness"  # the high's material roughness at the hit (glTF metallic-roughness)
    METALLIC = "metallic"  # the high's material metalness at the hit
    EMISSIVE = "emissive"  # the high's emitted colour at the hit, sRGB PNG


class ColorSource(enum.Enum):
    """Where --maps color takes its colour from."""

    AUTO = "auto"  # the high's base-colour texture, else its vertex colours
    TEXTURE = "texture"
    VERTEX = "vertex"
    PERLIN = "perlin"
    TURBULENCE = "turbulence"
    MARBLE = "marble"
    WOOD = "wood"


class RayNormals(enum.Enum):
    """What rays are cast along when there is no cage (see raysource.py)."""

    SMOOTH = "smooth"  # the low's normals averaged over every corner at the same position
    LOW = "low"  # the low's own normals, split where its edges are hard


class Match(enum.Enum):
    """How low parts find their high parts (see parts.py)."""

    AUTO = "auto"  # by name when both meshes have more than one named part, else off
    NAME = "name"  # X, X_low, X_lo against X, X_high, X_hi, X_high*
    OFF = "off"  # every low part against the whole high


class MipMode(enum.Enum):
    FILTER = "filter"  # filter each level from the one above (coverage-weighted)
    REBAKE = "rebake"  # ray-cast each level anew, supersampled over its footprint


class MipContainer(enum.Enum):
    FILES = "files"  # one file per level: normal_mip1.png, ...
    EXR = "exr"  # one mipmapped OpenEXR per map: normal_mips.exr


def parse_maps(text: str) -> frozenset[MapKind]:
    """'normal,height' -> {MapKind.NORMAL, MapKind.HEIGHT}."""
    names = [t.strip().lower() for t in str(text).split(",") if t.strip()]
    if not names:
        raise OptionError("--maps needs at least one of: " + ", ".join(k.value for k in MapKind))
    out = set()
    for name in names:
        try:
            out.add(MapKind(name))
        except ValueError:
            raise OptionError(f"unknown map {name!r}; choose from " + ", ".join(k.value for k in MapKind)) from None
    return frozenset(out)


def parse_light(text: str) -> tuple:
    """'X,Y,Z' or 'X,Y,Z,INTENSITY' -> (x, y, z, intensity), intensity 1 by default."""
    try:
        vals = [float(v) for v in str(text).split(",")]
    except ValueError:
        vals = []
    if len(vals) not in (3, 4):
        raise OptionError(f"a light is X,Y,Z[,INTENSITY], got {text!r}")
    return tuple(vals) if len(vals) == 4 else tuple(vals) + (1.0,)


def parse_resolution(text: str) -> tuple[int, int]:
    """'1024' -> (1024, 1024); '2048x1024' -> (width 2048, height 1024)."""
    parts = str(text).lower().split("x")
    try:
        nums = [int(p) for p in parts]
    except ValueError:
        raise OptionError(f"resolution must be N or WxH, got {text!r}") from None
    if len(nums) == 1:
        nums = nums * 2
    if len(nums) != 2 or min(nums) < 1 or max(nums) > 16384:
        raise OptionError(f"resolution must be N or WxH with 1 <= N <= 16384, got {text!r}")
    return nums[0], nums[1]


@dataclasses.dataclass(frozen=True)
class BakeOptions:
    """How to bake.

    width, height : map size in texels.
    maps : which maps to write.
    front : how far outside the low surface rays search, as (value, relative): mesh units, or
        a fraction of the high mesh's bounding-box diagonal when relative. 0 searches only the
        surface itself. None (the default): measured, 1.5 times the largest low-to-high
        distance found along the low normals at 100,000 random points (searching up to 10%
        of the diagonal), at least 0.1% of the diagonal.
    rear : the same, inside the low surface.
    supersample : K, samples per texel along each axis (K*K per texel), >= 1.
    padding : texels of edge padding filled outward from the charts (0: none).
    format : normal-map file format.
    convention : green up (gl) or down (dx).
    tile_samples : samples held in memory at once (sets the tile height); bounds peak memory.
    threads : ray-casting threads (None: one per core).
    color_source : where the colour map comes from (ColorSource).
    color_frequency : solid-texture frequency, cycles per mesh unit.
    color_amplitude : solid-texture noise amplitude (marble vein turbulence, wood ring wobble).
    color_phase : solid-texture phase offset, radians.
    seed : noise seed of the solid textures.
    mips : write the mip chain of every map.
    mip_mode : filter the levels, or rebake them by ray casting.
    mip_container : one file per level, or one mipmapped EXR per map.
    normal_variance : keep each normal-map level's lost length (|mean n|) in the alpha channel.
    preview : also render preview.png (the compare sheet) and preview.json (its statistics).
    ray_normals : what rays are cast along: the low's normals averaged over every corner at the
        same position (smooth: the rays of both sides of a hard edge meet), or its own (low). The
        maps are encoded in the low's own frames either way. A cage, when given, decides instead.
    write_cage : also write cage.obj, the cage the bake used (the given one, or the low pushed out
        by `front` along the ray directions), to edit and bake with again.
    match : whether each low part is baked only against its own high parts, matched by name.
    ao_rays : occlusion rays per texel of the ambient-occlusion and bent-normal maps (K), >= 1,
        divided between its supersamples.
    thickness_rays : rays per texel of the thickness map; None: an eighth of ao_rays (at least
        4): thickness is as accurate with an eighth of AO's rays (docs/light-maps.md).
    ao_distance : how far occluders count, as front and rear; None (the default): 10% of the
        high's bounding-box diagonal.
    ao_include_low : the low occludes too (else only the high; with matched parts, all of it).
    lights : point lights of the light map, ((x, y, z, intensity), ...), mesh units.
    light_dirs : directional lights of the light map, ((x, y, z, intensity), ...), (x, y, z)
        the direction towards the light.
    bounces : the light map's bounces between the high's surfaces (bakery lightmap's path
        tracer: ao_rays paths per texel, Russian roulette after the bounces; albedo the high's
        base colour, 0.8 without materials); 0: direct light only, exact.
    strict : a chart whose texels mostly found no surface is an error, not a warning.
    name : a prefix for every output file (NAME_normal.png, NAME_low.glb), "" for none.
    high_normals : the high's shading normals: the file's as stored ("file"; smoothed by angle
        when it has none), or smoothed by angle whatever it stores ("angle").
    high_smooth_angle : degrees: normals smoothed by angle are split at edges whose faces meet
        at more than this (180: smooth everywhere; 0: one normal per face).
    high_normal_maps : the high's own normal textures perturb its normal at the hit for the
        normal and object_normal maps (a mid-poly high's detail baked in).
    curvature_scale : 1/mesh units, the |H| that curvature.png shows white (convex) or black
        (concave); None: the 99th percentile of the bake's own |H|.
    id_source : what the ID map colours: "material", "part", "vertex" colours, or "auto" (the
        first of them the high has).
    udim : "auto" (tiles when the low's UVs leave 0..1), "on" (always tiles), "off" (a low
        outside 0..1 is an error).
    names : file names: "bakery" (normal.png ...) or "painter" (Substance 3D Painter's mesh-map
        suffixes, so it assigns every map to its slot).
    """

    width: int = 1024
    height: int = 1024
    maps: frozenset = frozenset({MapKind.NORMAL, MapKind.HEIGHT})
    front: tuple | None = None
    rear: tuple | None = None
    supersample: int = 1
    padding: int = 16
    format: Format = Format.PNG16
    convention: Convention = Convention.GL
    tile_samples: int = 1 << 17
    threads: int | None = None
    color_source: "ColorSource" = None
    color_frequency: float = 4.0
    color_amplitude: float = 2.0
    color_phase: float = 0.0
    seed: int = 0
    mips: bool = False
    mip_mode: str = "filter"
    mip_container: str = "files"
    normal_variance: bool = False
    preview: bool = False
    ray_normals: RayNormals = RayNormals.SMOOTH
    write_cage: bool = False
    match: Match = Match.AUTO
    ao_rays: int = 64
    thickness_rays: int | None = None
    ao_distance: tuple | None = None
    ao_include_low: bool = False
    lights: tuple = ()
    light_dirs: tuple = ()
    bounces: int = 0
    strict: bool = False
    name: str = ""
    high_normals: str = "file"
    high_smooth_angle: float = 40.0
    high_normal_maps: bool = True
    curvature_scale: float | None = None
    id_source: str = "auto"
    udim: str = "auto"
    names: str = "bakery"
    uv_set: str | None = None

    def __post_init__(self):
        if self.color_source is None:
            object.__setattr__(self, "color_source", ColorSource.AUTO)
        if self.mip_mode not in ("filter", "rebake") or self.mip_container not in ("files", "exr"):
            raise OptionError("--mip-mode is filter or rebake; --container is files or exr")
        if not (1 <= self.width <= 16384 and 1 <= self.height <= 16384):
            raise OptionError(f"map size must be 1..16384 texels, got {self.width}x{self.height}")
        if not 1 <= self.supersample <= 16:
            raise OptionError(f"--supersample must be 1..16, got {self.supersample}")
        if not 0 <= self.padding <= 4096:
            raise OptionError(f"--padding must be 0..4096 texels, got {self.padding}")
        if MapKind.LIGHT in self.maps and not (self.lights or self.light_dirs):
            raise OptionError("--maps light needs lights: --light X,Y,Z[,I] or --light-dir X,Y,Z[,I]")
        if not 0 <= self.bounces <= 64:
            raise OptionError(f"--bounces must be 0..64, got {self.bounces}")
        if self.bounces and MapKind.LIGHT not in self.maps:
            raise OptionError("--bounces is for the light map: add light to --maps")
        for spec in tuple(self.lights) + tuple(self.light_dirs):
            if len(spec) != 4 or not all(np.isfinite(spec)) or spec[3] < 0:
                raise OptionError(f"a light is X,Y,Z,INTENSITY with a finite position and intensity >= 0, got {spec}")
        if any(not any(d[:3]) for d in self.light_dirs):
            raise OptionError("--light-dir needs a direction other than 0,0,0")
        if not 1 <= self.ao_rays <= 65536:
            raise OptionError(f"--ao-rays must be 1..65536, got {self.ao_rays}")
        if self.thickness_rays is not None and not 1 <= self.thickness_rays <= 65536:
            raise OptionError(f"--thickness-rays must be 1..65536, got {self.thickness_rays}")
        if self.high_normals not in ("file", "angle"):
            raise OptionError(f"--high-normals is file or angle, got {self.high_normals!r}")
        if not 0.0 <= self.high_smooth_angle <= 180.0:
            raise OptionError(f"--high-smooth-angle must be 0..180 degrees, got {self.high_smooth_angle}")
        if self.id_source not in ("auto", "material", "part", "vertex"):
            raise OptionError(f"--id-source is auto, material, part or vertex, got {self.id_source!r}")
        if self.udim not in ("auto", "on", "off"):
            raise OptionError(f"--udim is auto, on or off, got {self.udim!r}")
        if self.names not in ("bakery", "painter"):
            raise OptionError(f"--names is bakery or painter, got {self.names!r}")
        if self.name and not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9._-]*", self.name):
            raise OptionError(f"--name is a file-name prefix of letters, digits, '.', '_' and '-', got {self.name!r}")
        for name in ("front", "rear", "ao_distance"):
            spec = getattr(self, name)
            if spec is not None and not isinstance(spec, tuple):
                object.__setattr__(self, name, parse_distance(spec))

    @property
    def thickness_rays_resolved(self) -> int:
        """The thickness map's rays per texel: as given, else an eighth of ao_rays, at least 4."""
        return self.thickness_rays if self.thickness_rays is not None else max(4, self.ao_rays // 8)

    def to_dict(self) -> dict:
        def dist(spec):
            if spec is None:
                return "auto"
            value, rel = spec
            return f"{value * 100:g}%" if rel else value

        return {
            "width": self.width,
            "height": self.height,
            "maps": sorted(k.value for k in self.maps),
            "front": dist(self.front),
            "rear": dist(self.rear),
            "supersample": self.supersample,
            "padding": self.padding,
            "format": self.format.value,
            "convention": self.convention.value,
            "ray_normals": self.ray_normals.value,
            "match": self.match.value,
            "high_normals": self.high_normals,
            "high_smooth_angle": self.high_smooth_angle,
        } | ({"name": self.name} if self.name else {}) | ({"color_source": self.color_source.value, "color_frequency": self.color_frequency,
              "color_amplitude": self.color_amplitude, "color_phase": self.color_phase, "seed": self.seed}
             if MapKind.COLOR in self.maps else {}) | (
            {"mips": True, "mip_mode": self.mip_mode, "mip_container": self.mip_container,
             "normal_variance": self.normal_variance} if self.mips else {}) | (
            {"ao_rays": self.ao_rays, "ao_distance": dist(self.ao_distance) if self.ao_distance else "10%",
             "ao_include_low": self.ao_include_low}
            | ({"thickness_rays": self.thickness_rays_resolved} if MapKind.THICKNESS in self.maps else {})
            if {MapKind.AO, MapKind.THICKNESS, MapKind.BENT_NORMAL} & self.maps else {}) | (
            {"lights": [list(p) for p in self.lights], "light_dirs": [list(d) for d in self.light_dirs]}
            | ({"bounces": self.bounces, "light_paths": self.ao_rays} if self.bounces else {})
            if MapKind.LIGHT in self.maps else {}) | (
            {"curvature_scale": self.curvature_scale or "auto"} if MapKind.CURVATURE in self.maps else {}) | (
            {"id_source": self.id_source} if MapKind.ID in self.maps else {}) | (
            {"high_normal_maps": self.high_normal_maps}
            if {MapKind.NORMAL, MapKind.OBJECT_NORMAL} & self.maps else {}) | (
            {"udim": self.udim} if self.udim != "auto" else {}) | (
            {"names": self.names} if self.names != "bakery" else {}) | (
            {"uv_set": self.uv_set} if self.uv_set is not None else {})


class Order(enum.Enum):
    """Which comes first when bakery makes the low itself."""

    SIMPLIFY_FIRST = "simplify-first"  # fast-simplification, then xatlas on the low (fast)
    UV_FIRST = "uv-first"  # xatlas on the high, then UV-preserving quadric collapse (pymeshlab)


@dataclasses.dataclass(frozen=True)
class LowOptions:
    """How bakery makes the low when none is given (and UVs for a low that has none).

    faces : target triangle count; None: `ratio` of the high's.
    ratio : target fraction of the high's triangles (default 0.02 when neither is set).
    order : simplify-first or uv-first.
    uv : parameterization method (see bakery.low.uv.UVMethod).
    texels_per_unit : xatlas texel density in texels per mesh unit; 0 lets xatlas choose.
    chart_padding : texels between charts in the atlas.
    uv_timeout : seconds xatlas may run before the box-projection fallback is used.
    """

    faces: int | None = None
    ratio: float | None = None
    order: Order = Order.SIMPLIFY_FIRST
    uv: str = "xatlas"
    texels_per_unit: float = 0.0
    chart_padding: int = 4
    uv_timeout: float = 600.0

    def __post_init__(self):
        if self.faces is not None and self.ratio is not None:
            raise OptionError("give --faces or --ratio, not both")
        if self.faces is not None and self.faces < 4:
            raise OptionError(f"--faces must be at least 4, got {self.faces}")
        if self.ratio is not None and not 0 < self.ratio <= 1:
            raise OptionError(f"--ratio must be in (0, 1], got {self.ratio}")
        if self.chart_padding < 0 or self.texels_per_unit < 0 or self.uv_timeout <= 0:
            raise OptionError("--chart-padding and --texels-per-unit must be >= 0, --uv-timeout > 0")

    def to_dict(self) -> dict:
        return {"faces": self.faces, "ratio": self.ratio, "order": self.order.value, "uv": self.uv,
                "texels_per_unit": self.texels_per_unit, "chart_padding": self.chart_padding}


@dataclasses.dataclass(frozen=True)
class LightmapOptions:
    """How to bake a scene's light map (`bakery lightmap`).

    res : the map's size in texels (square); None with texels_per_unit: the atlas's own size.
    texels_per_unit : texel density of a made atlas, texels per mesh unit (0: packed into res).
    samples : paths per texel, spread over its footprint (the points of its 4 x 4 grid that lie
        on its own triangle).
    bounces : reflections traced in full; roulette : then on with Russian roulette (unbiased:
        every bounce counted), else stop there.
    sky : (r, g, b) linear radiance of a uniform sky, or None; env : a folder of six cube faces
        (px nx py ny pz nz, bakery envmap's), or None.
    denoise : Intel Open Image Denoise on the map (albedo and normal guides, chart-aware).
    seed : the random numbers' seed. padding : texels of edge padding.
    allow_overlap : a TEXCOORD_1 whose charts overlap is baked anyway (else an error).
    chart_padding : texels between the charts of a made atlas.
    gather : final gathering: a first pass at a quarter of the samples, then each sample's
        first bounce reads the first pass's map where it lands (more than GATHER_NEAR texels
        away, on a surface's front) instead of tracing on.
    """

    res: int | None = 512
    texels_per_unit: float = 0.0
    samples: int = 1024
    bounces: int = 3
    roulette: bool = True
    sky: tuple | None = None
    env: str | None = None
    denoise: bool = False
    seed: int = 0
    padding: int = 4
    allow_overlap: bool = False
    chart_padding: int = 4
    gather: bool = False

    def __post_init__(self):
        if self.res is not None and not 1 <= self.res <= 16384:
            raise OptionError(f"--res must be 1..16384 texels, got {self.res}")
        if self.res is None and not self.texels_per_unit > 0:
            raise OptionError("give --res N or --texels-per-unit T")
        if not 1 <= self.samples <= 1 << 20:
            raise OptionError(f"--samples must be 1..1048576, got {self.samples}")
        if not 0 <= self.bounces <= 64:
            raise OptionError(f"--bounces must be 0..64, got {self.bounces}")
        if self.sky is not None and (len(self.sky) != 3 or not all(np.isfinite(self.sky)) or min(self.sky) < 0):
            raise OptionError(f"--sky is R,G,B radiance >= 0, got {self.sky}")

    def to_dict(self) -> dict:
        return {"res": self.res, "texels_per_unit": self.texels_per_unit, "samples": self.samples,
                "bounces": self.bounces, "roulette": self.roulette, "sky": None if self.sky is None else list(self.sky),
                "env": self.env, "denoise": self.denoise, "seed": self.seed, "padding": self.padding,
                "allow_overlap": self.allow_overlap, "gather": self.gather}
