"""The Khronos glTF Validator (npm gltf-validator, installed once into a cache), for the tests
that check bakery's GLB files: validate(paths) -> one {f, e (errors), w (warnings), m (their
codes)} per file; the calling test skips when it cannot be installed."""

import json
import os
import subprocess

import pytest

CACHE = os.path.join(os.path.expanduser("~"), ".cache", "bakery-test-gltf-validator")


def validate(paths) -> list[dict]:
    if not os.path.exists(os.path.join(CACHE, "node_modules", "gltf-validator")):
        os.makedirs(CACHE, exist_ok=True)
        r = subprocess.run(["npm", "install", "--prefix", CACHE, "gltf-validator@2.0.0-dev.3.10"], capture_output=True,
                           text=True, timeout=300)
        if r.returncode != 0:
            pytest.skip(f"cannot install gltf-validator: {r.stderr.strip().splitlines()[-1:]}")
    script = ("const v = require('gltf-validator'); const fs = require('fs');"
              "(async () => { for (const f of process.argv.slice(1)) {"
              " const r = await v.validateBytes(new Uint8Array(fs.readFileSync(f)));"
              " console.log(JSON.stringify({f, e: r.issues.numErrors, w: r.issues.numWarnings,"
              " m: r.issues.messages.filter(x => x.severity < 2).map(x => x.code)})); } })();")
    r = subprocess.run(["node", "-e", script, *map(str, paths)], capture_output=True, text=True, timeout=120,
                       env=dict(os.environ, NODE_PATH=os.path.join(CACHE, "node_modules")))
    assert r.returncode == 0, r.stderr
    results = [json.loads(line) for line in r.stdout.strip().splitlines()]
    assert len(results) == len(list(paths))
    return results
