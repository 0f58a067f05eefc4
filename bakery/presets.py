"""`--quality draft|balanced|production`: named sets of the knobs that trade speed for accuracy,
chosen from the curves `bakery bench` measures (docs/trade.md). A preset
sets only the knobs a command line leaves at their defaults; the report names the preset and
every value it set. The map size and the low's triangle budget (--ratio stays at its default)
are not what a preset trades: they are the asset's choices, and the bench shows what each costs.
--mip-mode is filter in all three: rebake measured the same error at three times the time."""

from __future__ import annotations

# knob (the long option's name, underscored) -> value
PRESETS = {
    "draft": {"supersample": 1, "ao_rays": 16, "mip_mode": "filter", "ray_normals": "smooth", "ratio": 0.02,
              "order": "simplify-first"},
    "balanced": {"supersample": 2, "ao_rays": 64, "mip_mode": "filter", "ray_normals": "smooth", "ratio": 0.02,
                 "order": "simplify-first"},
    "production": {"supersample": 4, "ao_rays": 256, "mip_mode": "filter", "ray_normals": "smooth", "ratio": 0.02,
                   "order": "uv-first"},
}

# the knobs that apply only when bakery makes the low
LOW_KNOBS = ("ratio", "order")


def resolve(name: str | None, given: dict, *, makes_low: bool) -> tuple[dict, dict | None]:
    """The preset's values for the knobs not given on the command line.

    given : knob -> True when the command line (or a settings file) set it. Returns (values to
    apply, the report's record {"preset", "set", "overridden"} or None without a preset).
    """
    if name is None:
        return {}, None
    preset = PRESETS[name]
    apply = {k: v for k, v in preset.items() if not given.get(k) and (makes_low or k not in LOW_KNOBS)}
    if "ratio" in apply and given.get("faces"):
        del apply["ratio"]  # --faces sets the low's size
    record = {"preset": name, "set": dict(apply),
              "overridden": sorted(k for k in preset if given.get(k) or (k == "ratio" and given.get("faces")))}
    return apply, record
