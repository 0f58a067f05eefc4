"""Options of a bake, one frozen dataclass, every field with its unit and default."""

from __future__ import annotations

import dataclasses
import enum

from .conventions import Convention, parse_distance
from .errors import OptionError
from .imageio import Format


class MapKind(enum.Enum):
    """A map a bake can produce."""

    NORMAL = "normal"  # tangent-space normal map
    HEIGHT = "height"  # signed distance along the low normal, mesh units, float EXR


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
        surface itself.
    rear : the same, inside the low surface.
    supersample : K, samples per texel along each axis (K*K per texel), >= 1.
    padding : texels of edge padding filled outward from the charts (0: none).
    format : normal-map file format.
    convention : green up (gl) or down (dx).
    tile_samples : samples held in memory at once (sets the tile height); bounds peak memory.
    threads : ray-casting threads (None: one per core).
    """

    width: int = 1024
    height: int = 1024
    maps: frozenset = frozenset({MapKind.NORMAL, MapKind.HEIGHT})
    front: tuple = (0.05, True)
    rear: tuple = (0.05, True)
    supersample: int = 1
    padding: int = 16
    format: Format = Format.PNG16
    convention: Convention = Convention.GL
    tile_samples: int = 1 << 17
    threads: int | None = None

    def __post_init__(self):
        if not (1 <= self.width <= 16384 and 1 <= self.height <= 16384):
            raise OptionError(f"map size must be 1..16384 texels, got {self.width}x{self.height}")
        if not 1 <= self.supersample <= 16:
            raise OptionError(f"--supersample must be 1..16, got {self.supersample}")
        if not 0 <= self.padding <= 4096:
            raise OptionError(f"--padding must be 0..4096 texels, got {self.padding}")
        for name in ("front", "rear"):
            spec = getattr(self, name)
            if not isinstance(spec, tuple):
                object.__setattr__(self, name, parse_distance(spec))

    def to_dict(self) -> dict:
        def dist(spec):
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
        }
