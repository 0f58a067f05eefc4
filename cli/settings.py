"""Settings files: `--config asset.toml` and `bakery config --print`.

A settings file has a `[bake]` table (any bake option by its long flag name, dashes or
underscores: `res = 2048`, `maps = "normal,height"`, `ao-rays = 128`, `low = "crate_low.obj"`)
and a `[low]` table (the options of a generated low: `faces`, `ratio`, `order`, `uv`,
`texels-per-unit`, `chart-padding`, `uv-timeout`). Its values become the command's defaults, so
flags given on the command line override them; relative paths are relative to the file. A key
the command does not know is an error naming the key and the file.
"""

from __future__ import annotations

import json
import math
import os

import click

# the options of a generated low: the [low] table
LOW_PARAMS = ("faces", "ratio", "order", "uv_method", "texels_per_unit", "chart_padding", "uv_timeout")
# options whose values are paths (relative ones resolve against the settings file's folder)
PATH_PARAMS = ("low", "cage", "outdir", "env")
# what an option left unset means, for the comments of `bakery config --print`
UNSET = {"low": "not set: bakery makes the low", "cage": "not set: no cage", "outdir": "not set: given per run",
         "front": "not set: measured", "rear": "not set: measured", "ao_distance": "not set: 10% of the diagonal",
         "faces": "not set: from ratio", "lights": "none", "light_dirs": "none", "quality": "no preset"}
# not settings: what the file itself is, and what a run prints
NOT_SETTINGS = ("config", "help", "overwrite", "quiet", "as_json", "verbose")


def long_flag(param: click.Parameter) -> str | None:
    """The option's long name without dashes (`--ao-rays` -> `ao-rays`), or None."""
    for opt in getattr(param, "opts", ()):
        if opt.startswith("--"):
            return opt[2:]
    return None


def _key(name: str) -> str:
    return name.replace("_", "-")


def flags_of(command: click.Command) -> dict[str, click.Option]:
    """{long flag name (dashes): option} of a command's options that are settings."""
    return {_key(long_flag(p)): p for p in command.params
            if isinstance(p, click.Option) and long_flag(p) and p.name not in NOT_SETTINGS}


def read_toml(path: str) -> dict:
    """A TOML file's tables; click.BadParameter naming the file when it cannot be read or parsed."""
    import tomllib

    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except OSError as exc:
        raise click.BadParameter(f"cannot read {path}: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise click.BadParameter(f"{path} is not valid TOML: {exc}") from None


def load(path: str, command: click.Command, *, base: dict | None = None) -> dict:
    """A settings file as a click default_map {parameter name: value} for `command`.

    base : settings under the file's (a manifest's [defaults]), same form. Raises
    click.BadParameter naming the file and the key for anything the command does not take.
    """
    data = read_toml(path)
    out = dict(base or {})
    for table, entries in data.items():
        if table not in ("bake", "low") or not isinstance(entries, dict):
            raise click.BadParameter(f"{path}: unknown {'table' if isinstance(entries, dict) else 'key'} "
                                     f"{table!r} (settings go in [bake] and [low])")
        out.update(from_table(entries, command, table=table, where=f"{path} [{table}]",
                              folder=os.path.dirname(os.path.abspath(path))))
    return out


def from_table(entries: dict, command: click.Command, *, table: str | None, where: str, folder: str) -> dict:
    """{parameter name: value} of one table's entries. table None: both kinds of key allowed
    (a manifest's [defaults] and assets)."""
    flags = flags_of(command)
    out = {}
    for key, value in entries.items():
        option = flags.get(_key(key))
        if option is None or (table is not None and (table == "low") != (option.name in LOW_PARAMS)):
            raise click.BadParameter(f"{where}: unknown key {key!r}")
        if option.name in PATH_PARAMS and isinstance(value, str) and not os.path.isabs(value):
            value = os.path.normpath(os.path.join(folder, value))
        if option.multiple and not isinstance(value, list):
            value = [value]
        out[option.name] = value
    return out


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("inf" if v > 0 else "-inf")
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    return json.dumps(str(v))  # a TOML basic string


def dump(command: click.Command, values: dict, *, header: str) -> str:
    """TOML of every setting of `command` in `values` {parameter name: value}: [bake] then [low];
    unset options (None: a measured or derived default) as comments."""
    flags = flags_of(command)
    tables = {"bake": [], "low": []}
    for key, option in flags.items():
        if option.name not in values:
            continue
        v = values[option.name]
        line = f"# {key} =   ({UNSET.get(option.name, 'not set')})" \
            if v is None or (option.multiple and not v) else f"{key} = {_value(v)}"
        tables["low" if option.name in LOW_PARAMS else "bake"].append(line)
    parts = [header]
    for table, lines in tables.items():
        if lines:
            parts += ["", f"[{table}]", *lines]
    return "\n".join(parts) + "\n"
