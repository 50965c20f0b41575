"""The README's Layout section matches the package tree, and the packaged missions match missions/."""

from __future__ import annotations

import re
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
PACKAGE = REPO / "gcsplan"


def layout_block() -> str:
    """The ``gcsplan/`` tree drawn in the README's ``## Layout`` section (its first code block)."""
    text = (REPO / "README.md").read_text(encoding="utf-8")
    section = text.split("\n## Layout\n", 1)[1].split("\n## ", 1)[0]
    block = section.split("```\n", 2)[1]
    assert block.startswith("gcsplan/\n"), "the Layout block starts with the package folder"
    return block


def package_lines(block: str) -> list[str]:
    """The lines of the block inside ``gcsplan/`` (indented), without their descriptions."""
    lines = []
    for line in block.splitlines()[1:]:
        if not line.startswith("  "):
            break
        lines.append(re.split(r"\s{3,}", line.strip(), maxsplit=1)[0])
    return lines


def tree() -> tuple[set[str], set[str]]:
    """Every folder below gcsplan/ (as ``name/``) and every module at its top (``name.py``)."""
    dirs = {p.name + "/" for p in PACKAGE.rglob("*") if p.is_dir() and p.name != "__pycache__"}
    modules = {p.name for p in PACKAGE.glob("*.py")} - {"__init__.py", "__main__.py"}
    return dirs, modules


def test_layout_names_every_package_folder_and_top_level_module() -> None:
    named = set(" ".join(package_lines(layout_block())).split())
    dirs, modules = tree()
    assert not dirs - named, f"README Layout does not name the folder(s) {sorted(dirs - named)}"
    assert not modules - named, f"README Layout does not name the module(s) {sorted(modules - named)}"


def test_layout_names_nothing_that_is_gone() -> None:
    named = set(" ".join(package_lines(layout_block())).split())
    existing = {p.name + ("/" if p.is_dir() else "") for p in PACKAGE.rglob("*") if p.name != "__pycache__"}
    gone = {n for n in named if (n.endswith("/") or n.endswith(".py")) and n not in existing}
    assert not gone, f"README Layout names {sorted(gone)}, which gcsplan/ does not have"


def test_packaged_missions_are_the_missions_folder() -> None:
    """gcsplan/missions/ ships missions/ as package data: the same files, byte for byte."""
    kinds = ("*.yaml", "*.geojson", "*.txt")  # missions and the zone files they read (zones_from)
    source = {p.name: p.read_bytes() for k in kinds for p in (REPO / "missions").glob(k)}
    packaged = {p.name: p.read_bytes() for k in kinds for p in (PACKAGE / "missions").glob(k)}
    assert source, "missions/ holds the example missions"
    assert sorted(packaged) == sorted(source), "copy missions/* to gcsplan/missions/"
    for name, data in source.items():
        assert packaged[name] == data, f"gcsplan/missions/{name} differs from missions/{name}: copy it again"


def test_packaged_missions_are_package_data() -> None:
    text = (REPO / "pyproject.toml").read_text(encoding="utf-8")
    for kind in ("yaml", "geojson", "txt"):
        assert re.search(rf'^gcsplan = \[[^\]]*"missions/\*\.{kind}"', text, re.MULTILINE), kind
