"""The README and the manual: the README stays short, the manual builds with no warning
(`mkdocs build --strict`) and its command reference lists every command and option."""

import os
import subprocess
import sys

import click
import pytest

from cli.main import cli

ROOT = os.path.join(os.path.dirname(__file__), "..")


def test_the_readme_is_at_most_200_lines_and_starts_with_the_two_commands():
    lines = open(os.path.join(ROOT, "README.md"), encoding="utf-8").read().splitlines()
    assert len(lines) <= 200
    text = "\n".join(lines[:10])
    assert "pip install . && bakery demo" in text and "pip install '.[test]' && python -m pytest -q" in text


def test_the_manual_builds_strict_and_its_reference_has_every_command_and_option(tmp_path):
    pytest.importorskip("mkdocs")
    pytest.importorskip("mkdocs_click")
    site = tmp_path / "site"
    r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)], cwd=ROOT,
                       capture_output=True, text=True, timeout=300, env=dict(os.environ, NO_MKDOCS_2_WARNING="1"))
    assert r.returncode == 0, r.stderr[-3000:]
    page = (site / "cli" / "index.html").read_text(encoding="utf-8")
    missing = []
    for name, command in cli.commands.items():
        if f"bakery {name}" not in page:
            missing.append(name)
        for p in command.params:
            if isinstance(p, click.Option) and not p.hidden:
                flag = max(p.opts, key=len)
                if flag not in page:
                    missing.append(f"{name} {flag}")
    assert not missing, missing
