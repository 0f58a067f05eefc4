"""Light-map denoising with Intel Open Image Denoise (pyoidn, the extra ``bakery[denoise]``).

A light map is an atlas: texels side by side in the image can be metres apart in the scene, so
an image denoiser run over the whole map blends the light of one chart into its neighbours'.
Each chart (a connected island of covered texels) is denoised alone, in its own crop, with the
texels around it filled from its own edge (nearest covered texel), so the filter sees no other
chart's light. OIDN's RT filter (HDR) gets the texels' albedo and world normal as guides: it
keeps edges where the surface's material or orientation changes.
"""

from __future__ import annotations

import numpy as np

from bakery.errors import BakeryError

MARGIN = 8  # texels of the chart's own fill around its crop


def available() -> bool:
    import importlib.util

    return importlib.util.find_spec("pyoidn") is not None


def _require():
    try:
        import pyoidn
    except ImportError:
        raise BakeryError("--denoise needs Intel Open Image Denoise: pip install 'bakery[denoise]' "
                          "(the pyoidn package)") from None
    return pyoidn


def charts(coverage: np.ndarray) -> tuple[np.ndarray, int]:
    """(H, W) int32 chart label of every covered texel (0 elsewhere), and the count: covered
    texels that touch (8 neighbours) are one chart."""
    from scipy import ndimage

    labels, n = ndimage.label(coverage, structure=np.ones((3, 3), bool))
    return labels.astype(np.int32), int(n)


def denoise(E: np.ndarray, albedo: np.ndarray, normal: np.ndarray, coverage: np.ndarray, *,
            padding: int = 4) -> np.ndarray:
    """E (H, W, 3) float32 irradiance denoised chart by chart; texels outside every chart (the
    padding) take the nearest chart texel's denoised value, as the bake's padding did."""
    pyoidn = _require()
    from scipy import ndimage

    labels, n = charts(coverage)
    out = np.array(E, dtype=np.float32, copy=True)
    if n == 0:
        return out
    H, W = coverage.shape
    boxes = ndimage.find_objects(labels)
    for k, box in enumerate(boxes, start=1):
        r0, r1 = max(box[0].start - MARGIN, 0), min(box[0].stop + MARGIN, H)
        c0, c1 = max(box[1].start - MARGIN, 0), min(box[1].stop + MARGIN, W)
        mine = labels[r0:r1, c0:c1] == k
        # every texel of the crop takes its nearest texel of this chart (the others' light unseen)
        _, (ri, ci) = ndimage.distance_transform_edt(~mine, return_indices=True)
        crop = [np.ascontiguousarray(a[r0:r1, c0:c1][ri, ci], dtype=np.float32) for a in (E, albedo, normal)]
        color, alb, nrm = crop
        if min(color.shape[:2]) < 2:
            continue
        alb = np.clip(alb, 0.0, 1.0)
        nrm = np.clip(nrm, -1.0, 1.0)
        try:
            got = pyoidn.denoise(np.maximum(color, 0.0), alb, nrm, hdr=True, quality="high")
        except (RuntimeError, ValueError) as exc:
            raise BakeryError(f"Open Image Denoise failed: {exc}") from None
        got = np.where(np.isfinite(got), got, color)
        region = out[r0:r1, c0:c1]
        region[mine] = np.maximum(got[mine], 0.0)
    # the padding again, from the denoised charts
    if padding > 0:
        far, (ri, ci) = ndimage.distance_transform_edt(~coverage, return_indices=True)
        fill = (~coverage) & (far <= padding + 0.5) & coverage[ri, ci]
        out[fill] = out[ri[fill], ci[fill]]
    return out
