"""The documentation site builds without a warning, and the README stays short and linked."""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
README = ROOT / "README.md"
README_MAX_CHARS = 12_000
README_COMMANDS = (
    "```bash\n"
    "pip install . && predik compare paper-planar4 --out results/paper-planar4\n"
    'pip install -e ".[test]" && pytest -q\n'
    "```\n"
)


@pytest.mark.skipif(
    importlib.util.find_spec("mkdocs") is None,
    reason="mkdocs is not installed (the docs extra: pip install -e '.[docs]')",
)
def test_mkdocs_build_is_strict_clean(tmp_path: Path) -> None:
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    result = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
        env=env,
    )
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "index.html").is_file()
    assert (tmp_path / "design" / "index.html").is_file()


def test_readme_is_short_and_opens_with_the_two_commands() -> None:
    text = README.read_text(encoding="utf-8")
    assert len(text) <= README_MAX_CHARS, f"README.md has {len(text)} characters"
    assert text.startswith(README_COMMANDS)


def _anchors(page: Path) -> set[str]:
    """Explicit ``{#id}`` anchors of a Markdown page."""
    return set(re.findall(r"\{#([A-Za-z0-9_-]+)\}", page.read_text(encoding="utf-8")))


def test_readme_links_point_to_existing_files_and_anchors() -> None:
    text = README.read_text(encoding="utf-8")
    links = re.findall(r"\]\(([^)\s]+)\)", text)
    assert links
    for link in links:
        if re.match(r"[a-z]+://", link):
            continue
        path, _, anchor = link.partition("#")
        assert path, f"README.md links to {link!r}: an anchor of the README itself"
        target = ROOT / path
        assert target.exists(), f"README.md links to {link!r}, which does not exist"
        if anchor:
            assert anchor in _anchors(target), f"{path} has no anchor {{#{anchor}}}"
