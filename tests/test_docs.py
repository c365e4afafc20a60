"""The documentation holds together: README.md is a landing page, every relative link and anchor
resolves, and no results table is kept in two files (a copy drifts from its source)."""

import re
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
# The hand-written documentation (docs/policy_study/ holds what the study writes, not prose).
DOCS = [README, *sorted((ROOT / "docs").glob("*.md")), ROOT / "benchmarks" / "README.md"]
README_MAX_LINES = 200

LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
FENCE = re.compile(r"^\s*(```|~~~)")


def prose_lines(path: Path) -> list[tuple[int, str]]:
    """(line number, line) outside fenced and indented code blocks."""
    lines, in_fence = [], False
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        if FENCE.match(line):
            in_fence = not in_fence
            continue
        if not in_fence and not line.startswith(("    ", "\t")):
            lines.append((number, line))
    return lines


def github_anchor(heading: str) -> str:
    """The id GitHub gives a heading: lower case, punctuation but `-` and `_` dropped, spaces to `-`."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def anchors(path: Path) -> set[str]:
    seen: dict[str, int] = defaultdict(int)
    found = set()
    for _, line in prose_lines(path):
        match = re.match(r"#{1,6} (.+)", line)
        if match:
            anchor = github_anchor(match.group(1))
            found.add(anchor if seen[anchor] == 0 else f"{anchor}-{seen[anchor]}")
            seen[anchor] += 1
    return found


def relative_links(path: Path) -> list[tuple[int, str]]:
    return [
        (number, target)
        for number, line in prose_lines(path)
        for target in LINK.findall(line)
        if not re.match(r"[a-z][a-z0-9+.-]*:", target)  # https:, mailto: ...
    ]


def test_the_readme_is_a_landing_page_that_keeps_the_two_commands():
    text = README.read_text(encoding="utf-8")
    assert len(text.splitlines()) <= README_MAX_LINES
    assert "make demo" in text and "make test" in text
    assert "make test" in (ROOT / ".ci" / "run").read_text(encoding="utf-8")


def broken_links(path: Path) -> list[str]:
    broken = []
    for number, target in relative_links(path):
        file_part, _, anchor = target.partition("#")
        linked = (path.parent / file_part).resolve() if file_part else path
        if not linked.exists():
            broken.append(f"{path.name}:{number}: {target} (no such file)")
        elif anchor and linked.suffix == ".md" and anchor not in anchors(linked):
            broken.append(f"{path.name}:{number}: {target} (no heading with that anchor)")
    return broken


@pytest.mark.parametrize("path", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_and_anchor_resolves(path):
    broken = broken_links(path)
    assert not broken, "\n".join(broken)


def test_the_readme_links_every_doc():
    """Every manual the README points a newcomer to is one click away."""
    linked = {(README.parent / target.partition("#")[0]).resolve() for _, target in relative_links(README)}
    unlinked = [str(path.relative_to(ROOT)) for path in DOCS[1:] if path.resolve() not in linked]
    assert not unlinked


def test_the_documentation_stands_alone():
    for path in DOCS:
        assert "../shared" not in path.read_text(encoding="utf-8"), path
        assert "/work/shared" not in path.read_text(encoding="utf-8"), path


def test_no_table_row_is_kept_twice():
    """A table row of results is kept in one place; the others link to it."""
    places_of: dict[str, list[str]] = defaultdict(list)
    for path in DOCS:
        for number, line in prose_lines(path):
            row = line.strip()
            if row.startswith("|") and re.search(r"\d", row) and not re.fullmatch(r"[|\-: ]+", row):
                places_of[row].append(f"{path.relative_to(ROOT)}:{number}")
    copies = {row: places for row, places in places_of.items() if len(places) > 1}
    assert not copies, "\n".join(f"{places}: {row[:90]}" for row, places in copies.items())


def test_the_checks_catch_what_they_look_for(tmp_path):
    """The helpers above tell headings apart as GitHub does and find a broken file or anchor."""
    page = tmp_path / "page.md"
    page.write_text(
        "# Title\n\n## Running on a UR (`--robot.type=ur_ff`)\n\n## Title\n\n    [code](nowhere.md)\n"
        "[ok](#title-1) [gone](#running-on-a-ur) [missing](other.md) [web](https://example.org)\n"
    )
    assert anchors(page) == {"title", "running-on-a-ur---robottypeur_ff", "title-1"}
    assert github_anchor("π0.5 with RTC") == "π05-with-rtc"
    assert [problem.split(": ", 1)[1] for problem in broken_links(page)] == [
        "#running-on-a-ur (no heading with that anchor)",
        "other.md (no such file)",
    ]
