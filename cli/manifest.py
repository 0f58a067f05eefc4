"""Batch manifests (`bakery batch MANIFEST.toml`): assets, each a `bakery bake` command line.

```toml
[defaults]              # any bake option by its long name (dashes or underscores)
res = 1024
maps = "normal,height"

[[asset]]
name = "crate"          # unique; outputs go to out/<name> unless `out` says otherwise
high = "crate/high.obj"
low = "crate/low.obj"   # optional, as are cage, out, prefix and any option overriding the defaults
res = 2048
```

An asset with `scene` instead of `high` is a light-map scene: `bakery lightmap SCENE` with the
asset's own keys as its options (`res`, `samples`, `bounces`, `sky`, `denoise`, ...; the
[defaults] are bake options and do not apply to it):

```toml
[[asset]]
name = "atrium"
scene = "levels/atrium.glb"
samples = 512
sky = "0.8,0.9,1.0"
```

Paths are relative to the manifest's folder. `prefix` names the files (`prefix = "crate"`, or
`prefix = true` for the asset's name: crate_normal.png); the bake option `--name` has that job on
a command line, and `name` is the asset's own here.
"""

from __future__ import annotations

import os
import re

import click

from .settings import flags_of, from_table, read_toml

ASSET_KEYS = ("name", "high", "scene", "out", "prefix")


def _lightmap_command() -> click.Command:
    from cli.commands.lightmap import lightmap

    return lightmap


def load(path: str, bake_command: click.Command):
    """The manifest's assets (bakery.batch.runner.Asset, in order). Raises click.BadParameter naming
    the file, the asset and the key for anything wrong in it."""
    from bakery.batch.runner import Asset

    data = read_toml(path)
    folder = os.path.dirname(os.path.abspath(path))
    unknown = set(data) - {"defaults", "asset"}
    if unknown:
        raise click.BadParameter(f"{path}: unknown key {sorted(unknown)[0]!r} (a manifest has [defaults] and "
                                 "[[asset]] tables)")
    entries = data.get("asset")
    if not isinstance(entries, list) or not entries:
        raise click.BadParameter(f"{path}: no [[asset]] tables")
    defaults = dict(data.get("defaults", {}))
    default_prefix = defaults.pop("prefix", None)
    base = from_table(defaults, bake_command, table=None, where=f"{path} [defaults]", folder=folder)
    flags = {o.name: o for o in flags_of(bake_command).values()}
    assets, seen = [], set()
    for i, entry in enumerate(entries):
        where = f"{path} [[asset]] {i + 1}"
        name = entry.get("name")
        if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9._-]*", name):
            raise click.BadParameter(f"{where}: `name` must be a file-name-safe string, got {name!r}")
        if name in seen:
            raise click.BadParameter(f"{where}: the name {name!r} is used twice")
        seen.add(name)
        where = f"{path} asset {name!r}"
        if "scene" in entry:
            assets.append(_scene_asset(entry, name, where, folder))
            continue
        if not isinstance(entry.get("high"), str):
            raise click.BadParameter(f"{where}: `high` (the high mesh's path) is required, or `scene` (a light-map "
                                     "scene's)")
        high = os.path.normpath(os.path.join(folder, entry["high"]))
        out = os.path.normpath(os.path.join(folder, entry.get("out", os.path.join("out", name))))
        prefix = entry.get("prefix", default_prefix)
        prefix = name if prefix is True else (prefix or "")
        options = dict(base)
        options.update(from_table({k: v for k, v in entry.items() if k not in ASSET_KEYS}, bake_command, table=None,
                                  where=where, folder=folder))
        if prefix:
            options["name"] = prefix
        args = [high, "-o", out]
        for pname, value in options.items():
            args += _flag_args(flags[pname], value)
        inputs = [high] + [options[k] for k in ("low", "cage") if options.get(k)]
        report = os.path.join(out, f"{prefix}_report.json" if prefix else "report.json")
        assets.append(Asset(name=name, args=args, inputs=inputs, report=report))
    return assets


def _scene_asset(entry: dict, name: str, where: str, folder: str):
    """A light-map asset: `bakery lightmap SCENE -o OUT` with the entry's other keys as options."""
    from bakery.batch.runner import Asset

    command = _lightmap_command()
    if not isinstance(entry["scene"], str):
        raise click.BadParameter(f"{where}: `scene` is the scene file's path")
    if "high" in entry or "prefix" in entry:
        raise click.BadParameter(f"{where}: a light-map asset (`scene`) takes no `{'high' if 'high' in entry else 'prefix'}`")
    scene = os.path.normpath(os.path.join(folder, entry["scene"]))
    out = os.path.normpath(os.path.join(folder, entry.get("out", os.path.join("out", name))))
    options = from_table({k: v for k, v in entry.items() if k not in ASSET_KEYS}, command, table=None, where=where,
                         folder=folder)
    flags = {o.name: o for o in flags_of(command).values()}
    args = [scene, "-o", out]
    for pname, value in options.items():
        args += _flag_args(flags[pname], value)
    inputs = [scene]
    return Asset(name=name, args=args, inputs=inputs, report=os.path.join(out, "report.json"), command="lightmap")


def _flag_args(option: click.Option, value) -> list[str]:
    """The command-line words that give `option` this value."""
    flag = next(o for o in option.opts if o.startswith("--"))
    if option.is_flag:
        return [flag] if value else []
    if value is None:
        return []
    values = value if option.multiple else [value]
    out = []
    for v in values:
        out += [flag, str(v).lower() if isinstance(v, bool) else str(v)]
    return out


def check(asset, bake_command: click.Command) -> str | None:
    """Parse the asset's command line as `bakery bake` would (types, ranges, choices): None, or
    the one-line problem."""
    command = bake_command if asset.command == "bake" else _lightmap_command()
    try:
        command.make_context(asset.command, [str(a) for a in asset.args], resilient_parsing=False)
    except click.ClickException as exc:
        return exc.format_message()
    return None
