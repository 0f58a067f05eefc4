"""Matching the low's named parts with the high's, by name, as professional bakers do.

A low part ``X``, ``X_low`` or ``X_lo`` is baked only against the high parts named ``X``,
``X_high``, ``X_hi`` or starting with ``X_high`` (so ``X_high_bolts`` goes with ``X``), case
insensitive. A low part that matches nothing is baked against the whole high. Parts are OBJ
objects (or groups) and glTF nodes (see :class:`bakery.mesh.Mesh`).

Each low part is a *group* of the bake: its rays are cast against a scene of its own high
parts (rays.SceneSet), its search distances are measured on its own, so that a matched bake
equals the bake of each low part alone with its own high parts.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from bakery.config import Match
from bakery.mesh import Mesh

LOW_SUFFIXES = ("_low", "_lo")


def base_name(low_name: str) -> str:
    """The name a low part matches by: lower case, without a _low / _lo suffix."""
    n = low_name.lower()
    for suffix in LOW_SUFFIXES:
        if n.endswith(suffix) and len(n) > len(suffix):
            return n[: -len(suffix)]
    return n


def matches(base: str, high_name: str) -> bool:
    """Whether a high part belongs to the low part of this base name."""
    h = high_name.lower()
    return bool(base) and (h in (base, base + "_high", base + "_hi") or h.startswith(base + "_high"))


def named_parts(mesh: Mesh) -> int:
    """How many named (non-empty) parts a mesh has."""
    return sum(1 for n in mesh.part_names if n)


@dataclasses.dataclass(frozen=True)
class Matching:
    """Which high triangles each low part is baked against.

    mode : the mode used (NAME or OFF after resolving AUTO)
    group : (F_low,) int64 group of each low triangle (one group per low part), or None (one group)
    names : the low part of each group
    high_faces : per group, (k,) int64 the high triangles it sees
    high_parts : per group, the names of its high parts ([] where it matched nothing: the whole high)
    unclaimed : high parts no low part matched
    """

    mode: Match
    group: np.ndarray | None = None
    names: tuple = ()
    high_faces: tuple = ()
    high_parts: tuple = ()
    unclaimed: tuple = ()

    @property
    def groups(self) -> int:
        return max(1, len(self.names))

    @property
    def unmatched(self) -> list[str]:
        """Low parts baked against the whole high because no high part matched them."""
        return [n for n, h in zip(self.names, self.high_parts) if not h]

    def report(self) -> dict:
        if self.mode is Match.OFF:
            return {"match": "off"}
        return {"match": self.mode.value, "unmatched_low": self.unmatched, "unclaimed_high": list(self.unclaimed),
                "pairs": [{"low": n, "high": list(h) or "everything"} for n, h in zip(self.names, self.high_parts)]}


def match_parts(low: Mesh, high: Mesh, mode: Match = Match.AUTO) -> Matching:
    """Resolve `mode` and match the low's parts with the high's by name."""
    if mode is Match.AUTO:
        mode = Match.NAME if named_parts(low) > 1 and named_parts(high) > 1 else Match.OFF
    if mode is Match.OFF:
        return Matching(Match.OFF)
    low_part = low.part if low.part is not None else np.zeros(low.n_faces, np.int64)
    low_names = low.part_names if low.part is not None else ("",)
    high_part = high.part if high.part is not None else np.zeros(high.n_faces, np.int64)
    high_names = high.part_names if high.part is not None else ("",)
    # the high's triangles of each part, in order
    order = np.argsort(high_part, kind="stable")
    bounds = np.searchsorted(high_part[order], np.arange(len(high_names) + 1))
    tris = [order[bounds[i]:bounds[i + 1]] for i in range(len(high_names))]
    everything = np.arange(high.n_faces)
    faces, parts, claimed = [], [], set()
    for name in low_names:
        mine = [i for i, h in enumerate(high_names) if matches(base_name(name), h) and len(tris[i])]
        claimed.update(mine)
        faces.append(np.sort(np.concatenate([tris[i] for i in mine])) if mine else everything)
        parts.append(tuple(high_names[i] for i in mine))
    unclaimed = tuple(h for i, h in enumerate(high_names) if i not in claimed)
    return Matching(Match.NAME, low_part, tuple(low_names), tuple(faces), tuple(parts), unclaimed)
