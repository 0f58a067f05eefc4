"""What a bake produces: its maps (per UDIM tile), coverage, hits, report, and the low as baked."""

from __future__ import annotations

import dataclasses
from typing import Optional

import numpy as np

from bakery.mesh import Mesh


@dataclasses.dataclass
class BakeResult:
    """Maps and diagnostics of a bake (arrays row 0 = top of the image).

    images : channel name (maps.CHANNELS) -> (H, W) or (H, W, k) float32, padded, not encoded:
        "normal" tangent-space unit vectors, "height" signed distance in mesh units, "color"
        linear light
    coverage : (H, W) bool texels inside a chart
    hit : (H, W) bool texels with at least one ray hit
    report : dict, the JSON report
    """

    images: dict
    coverage: np.ndarray
    hit: np.ndarray
    report: dict
    low: Optional[Mesh] = None  # the low as baked (with its normals)
    tangent: Optional[np.ndarray] = None  # (F, 3, 3) MikkTSpace tangents the map encodes
    sign: Optional[np.ndarray] = None  # (F, 3)
    rebaked: Optional[list] = None  # per level >= 1: (images dict, coverage) baked at that size
    cage: Optional[np.ndarray] = None  # (F, 3, 3) the cage's corner positions, when asked to write it
    # every image of the bake: (UDIM tile number or None, images, coverage, hit, rebaked); the
    # fields above are the first one's
    tiles: Optional[list] = None

    @property
    def normal(self) -> Optional[np.ndarray]:
        """(H, W, 3) tangent-space unit vectors, when a normal map was baked."""
        return self.images.get("normal")

    @property
    def height(self) -> np.ndarray:
        """(H, W) signed distance along the low normal, mesh units."""
        return self.images["height"]

    @property
    def color(self) -> Optional[np.ndarray]:
        """(H, W, 3) linear-light colour, when a colour map was baked."""
        return self.images.get("color")
