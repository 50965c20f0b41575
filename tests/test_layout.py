"""The docs match the package tree, the README is a front page, and the packaged missions match missions/.

``docs/architecture.md`` draws the package tree; the README is at most 300 lines, links only to docs that
exist, and opens with the two set-up commands that ``.ci/run`` and the tests rely on.
"""

from __future__ import annotations

import re
import shlex
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
PACKAGE = REPO / "gcsplan"
README = REPO / "README.md"
DOCS = REPO / "docs"
ARCHITECTURE = DOCS / "architecture.md"
README_MAX_LINES = 300
#: the README's two set-up commands: install and run the main job; install the test extras and run the tests
INSTALL_AND_RUN = "python3 -m pip install . && python3 -m gcsplan run missions/paper-nfz.yaml"
INSTALL_AND_TEST = "python3 -m pip install '.[test]' && python3 -m pytest"


def code_blocks(text: str) -> list[str]:
    """The fenced code blocks of a markdown text, without their fences (the info string dropped)."""
    return [m.group(1) for m in re.finditer(r"^```[^\n]*\n(.*?)^```$", text, re.MULTILINE | re.DOTALL)]


def layout_block() -> str:
    """The ``gcsplan/`` tree drawn in docs/architecture.md (the first code block that starts with it)."""
    text = ARCHITECTURE.read_text(encoding="utf-8")
    blocks = [b for b in code_blocks(text) if b.startswith("gcsplan/\n")]
    assert blocks, f"{ARCHITECTURE.relative_to(REPO)} has no code block starting with 'gcsplan/'"
    return blocks[0]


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
    assert not dirs - named, f"docs/architecture.md does not name the folder(s) {sorted(dirs - named)}"
    assert not modules - named, f"docs/architecture.md does not name the module(s) {sorted(modules - named)}"


def test_layout_names_nothing_that_is_gone() -> None:
    named = set(" ".join(package_lines(layout_block())).split())
    existing = {p.name + ("/" if p.is_dir() else "") for p in PACKAGE.rglob("*") if p.name != "__pycache__"}
    gone = {n for n in named if (n.endswith("/") or n.endswith(".py")) and n not in existing}
    assert not gone, f"docs/architecture.md names {sorted(gone)}, which gcsplan/ does not have"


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


def _anchor(heading: str) -> str:
    """GitHub's anchor of a markdown heading: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    text = path.read_text(encoding="utf-8")
    text = re.sub(r"^```.*?^```$", "", text, flags=re.MULTILINE | re.DOTALL)  # no headings inside code
    return {_anchor(m.group(1)) for m in re.finditer(r"^#{1,6} (.+)$", text, re.MULTILINE)}


def _local_links(path: Path) -> list[tuple[str, Path, str]]:
    """Every relative link of a markdown file as (as written, target file, anchor or "")."""
    out = []
    for target in re.findall(r"\]\(([^)\s]+)\)", path.read_text(encoding="utf-8")):
        if re.match(r"[a-z]+:", target):
            continue  # http:, https:, mailto:
        file_part, _, anchor = target.partition("#")
        out.append((target, (path.parent / file_part).resolve() if file_part else path, anchor))
    return out


def test_readme_is_a_front_page() -> None:
    n = len(README.read_text(encoding="utf-8").splitlines())
    assert n <= README_MAX_LINES, f"README.md has {n} lines, more than {README_MAX_LINES}: move reference to docs/"


def test_readme_links_every_docs_page_and_each_link_resolves() -> None:
    links = _local_links(README)
    linked = {f for _, f, _ in links}
    pages = sorted(DOCS.glob("*.md"))
    assert pages, "docs/ holds the reference"
    assert not [p.name for p in pages if p.resolve() not in linked], "README.md links every page of docs/"
    for path in [README, *pages]:
        for written, target, anchor in _local_links(path):
            where = f"{path.relative_to(REPO)}: link {written!r}"
            assert target.exists(), f"{where}: {target} does not exist"
            if anchor and target.suffix == ".md":
                assert anchor in _anchors(target), f"{where}: no heading with anchor #{anchor} in {target.name}"


def test_readme_opens_with_the_two_set_up_commands() -> None:
    """Install and run the main job; install the test extras and run the tests: as .ci/run and the tests do."""
    text = README.read_text(encoding="utf-8")
    first = code_blocks(text)[0]
    assert text.index("```") < text.index("\n## "), "the set-up commands come before the first section"
    assert first.splitlines() == [INSTALL_AND_RUN, INSTALL_AND_TEST], "README.md's first code block changed"
    ci = (REPO / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    assert any(line.strip().startswith(INSTALL_AND_TEST) for line in ci), ".ci/run runs the README's test command"
    # the run command's mission is the one `gcsplan run` uses without an argument (test_cli_run runs both)
    from gcsplan.cli import DEFAULT_RUN_MISSION

    mission = shlex.split(INSTALL_AND_RUN)[-1]
    assert (REPO / mission).is_file() and Path(mission).name == DEFAULT_RUN_MISSION
    assert (PACKAGE / "missions" / DEFAULT_RUN_MISSION).read_bytes() == (REPO / mission).read_bytes()


def test_readme_minimal_mission_is_valid(tmp_path: Path) -> None:
    """The README's minimal mission loads: every field checked, as a user would copy it."""
    from gcsplan.mission import load_mission

    text = README.read_text(encoding="utf-8")
    section = text.split("\n## A minimal mission\n", 1)[1].split("\n## ", 1)[0]
    path = tmp_path / "minimal.yaml"
    path.write_text(code_blocks(section)[0], encoding="utf-8")
    mission = load_mission(path)
    assert mission.name == "first-flight" and mission.safety_margin_m == 50
