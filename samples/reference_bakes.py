#!/usr/bin/env python3
"""Reference bakes: a fixed set of bakes through the command line, each output file's SHA-256
printed, so that two versions (or a change that must not change any output) can be compared
byte for byte.

    python samples/reference_bakes.py DIR [--bakery CMD]     # bake into DIR, write DIR/hashes.json
    python samples/reference_bakes.py --compare DIR_A DIR_B  # the files that differ

The scenes cover every map kind and path: the demo (with its displaced compare sheet), the
plane with supersampling and mips, the rounded box over a hard-edged cube (AO, thickness,
misses, distance, a written cage), two matched parts, light maps, a solid-texture colour bake
on spot, and a generated low (simplify-first). report.json files are compared without their
timings, commands and paths (which differ from run to run by nature).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shlex
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
VOLATILE = ("timings", "rays", "bakery", "inputs", "preview")  # report keys that differ by nature


def _scenes(folder: str) -> None:
    sys.path.insert(0, os.path.join(HERE, ".."))
    from bakery.mesh import load_mesh, save_obj, save_ply
    from bakery.scenes import RoundedBox, hard_cube, join_parts, two_parts, write_plane_scene

    os.makedirs(os.path.join(folder, "plane"), exist_ok=True)
    write_plane_scene(os.path.join(folder, "plane"), 128)
    box = os.path.join(folder, "box")
    os.makedirs(box, exist_ok=True)
    save_ply(os.path.join(box, "high.ply"), RoundedBox((1.0, 1.0, 1.0), 0.2).mesh(n_flat=24, n_bevel=8))
    save_obj(os.path.join(box, "low.obj"), hard_cube())
    parts = os.path.join(folder, "parts")
    os.makedirs(parts, exist_ok=True)
    highs, lows = two_parts()
    save_obj(os.path.join(parts, "high.obj"), join_parts(highs))
    save_obj(os.path.join(parts, "low.obj"), join_parts(lows))
    spot = os.path.join(HERE, "..", "tests", "data", "spot_triangulated.obj")
    m = load_mesh(spot)
    save_obj(os.path.join(folder, "spot.obj"), m)


def _jobs(folder: str) -> dict[str, list[str]]:
    s = lambda *p: os.path.join(folder, *p)  # noqa: E731
    spot = os.path.join(HERE, "..", "tests", "data", "spot_triangulated.obj")
    return {
        "demo": ["demo", s("out", "demo"), "--res", "256"],
        "plane": ["bake", s("plane", "high.ply"), "--low", s("plane", "low.obj"), "-o", s("out", "plane"), "--res",
                  "256", "--maps", "normal,height,bump,object_normal", "--supersample", "2", "--mips"],
        "box": ["bake", s("box", "high.ply"), "--low", s("box", "low.obj"), "-o", s("out", "box"), "--res", "256",
                "--front", "0.1", "--rear", "0.3", "--maps", "normal,height,ao,thickness,misses,distance",
                "--ao-rays", "16", "--write-cage"],
        "parts": ["bake", s("parts", "high.obj"), "--low", s("parts", "low.obj"), "-o", s("out", "parts"), "--res",
                  "256", "--front", "0.3", "--rear", "0.3"],
        "light": ["bake", s("plane", "high.ply"), "--low", s("plane", "low.obj"), "-o", s("out", "light"), "--res",
                  "128", "--maps", "light,ao", "--light", "0.5,0.5,1,2", "--light-dir", "1,1,1", "--ao-rays", "8",
                  "--supersample", "2"],
        "color": ["bake", spot, "--low", s("spot.obj"), "-o", s("out", "color"), "--res", "256", "--maps",
                  "color,normal", "--color-source", "marble"],
        "lowgen": ["bake", s("plane", "high.ply"), "-o", s("out", "lowgen"), "--res", "128", "--faces", "200"],
    }


def _hash(path: str) -> str:
    if os.path.basename(path).endswith("report.json"):
        with open(path) as fh:
            rep = json.load(fh)
        for k in VOLATILE:
            rep.pop(k, None)
        data = json.dumps(rep, sort_keys=True).encode()
    else:
        with open(path, "rb") as fh:
            data = fh.read()
    return hashlib.sha256(data).hexdigest()


def bake(folder: str, bakery: list[str]) -> dict:
    _scenes(folder)
    hashes = {}
    for name, args in _jobs(folder).items():
        r = subprocess.run(bakery + args + ["--quiet", "--overwrite"], capture_output=True, text=True)
        if r.returncode != 0:
            raise SystemExit(f"{name}: {r.stderr.strip()}")
        out = args[args.index("-o") + 1] if "-o" in args else args[1]
        for root, _, files in os.walk(out):
            for f in sorted(files):
                p = os.path.join(root, f)
                hashes[os.path.relpath(p, os.path.join(folder, "out"))] = _hash(p)
    with open(os.path.join(folder, "hashes.json"), "w") as fh:
        json.dump(hashes, fh, indent=1, sort_keys=True)
    return hashes


def compare(a: str, b: str) -> int:
    with open(os.path.join(a, "hashes.json")) as fh:
        ha = json.load(fh)
    with open(os.path.join(b, "hashes.json")) as fh:
        hb = json.load(fh)
    differ = sorted(k for k in ha.keys() & hb.keys() if ha[k] != hb[k])
    only_a, only_b = sorted(ha.keys() - hb.keys()), sorted(hb.keys() - ha.keys())
    print(f"{len(ha.keys() & hb.keys())} files in both, {len(differ)} differ")
    for k in differ:
        print(f"  differs: {k}")
    for k in only_a:
        print(f"  only in {a}: {k}")
    for k in only_b:
        print(f"  only in {b}: {k}")
    return 1 if differ or only_a or only_b else 0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("folder", nargs="?")
    ap.add_argument("--bakery", default=None, help="the bakery command to run (default: this Python's)")
    ap.add_argument("--compare", nargs=2, metavar=("A", "B"))
    args = ap.parse_args()
    if args.compare:
        raise SystemExit(compare(*args.compare))
    if not args.folder:
        ap.error("give a folder to bake into, or --compare A B")
    bakery = shlex.split(args.bakery) if args.bakery else [sys.executable, "-m", "cli"]
    hashes = bake(args.folder, bakery)
    print(f"{len(hashes)} files baked into {args.folder}; hashes in {os.path.join(args.folder, 'hashes.json')}")


if __name__ == "__main__":
    main()
