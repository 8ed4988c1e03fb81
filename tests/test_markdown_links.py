"""Every relative link and image of the repository's tracked Markdown files resolves: the file (or folder)
exists and is not ignored by git, and an ``#anchor`` into a Markdown file names one of its headings
(GitHub's slugs) or an explicit ``<a name>``/``id`` anchor. Links in fenced code blocks, code spans and
HTML comments are not links."""

from __future__ import annotations

import posixpath
import re
import subprocess
import unicodedata
from functools import cache
from pathlib import Path
from urllib.parse import unquote

import pytest

ROOT = Path(__file__).resolve().parent.parent

# ``](target)`` or ``](<target> "title")`` of an inline link or image (its text may hold brackets, images)
_INLINE = re.compile(
    r"\]\(\s*(<[^>\n]*>|[^\s)]*(?:\([^\s)]*\)[^\s)]*)*)(?:\s+(?:\"[^\"\n]*\"|'[^'\n]*'|\([^)\n]*\)))?\s*\)"
)
# ``[label]: target`` of a reference-style link
_REFERENCE = re.compile(r"^ {0,3}\[[^\]\n]+\]:\s*(<[^>\n]*>|\S+)", re.MULTILINE)
# ``<a href="...">``, ``<img src="...">`` and the like
_HTML_LINK = re.compile(r"<(?:a|img|source)\b[^>]*?\s(?:href|src)\s*=\s*[\"']([^\"']*)[\"']", re.IGNORECASE)
# ``<a name="...">`` and any ``id="..."``: anchors besides the headings
_HTML_ANCHOR = re.compile(r"<[a-z][^>]*?\s(?:name|id)\s*=\s*[\"']([^\"']+)[\"']", re.IGNORECASE)
_SCHEME = re.compile(r"^[a-zA-Z][a-zA-Z0-9+.-]*:|^//")
_FENCE = re.compile(r"^ {0,3}(`{3,}|~{3,})")
_ATX = re.compile(r"^ {0,3}(#{1,6})(?:[ \t]+(.*?))?(?:[ \t]+#+)?[ \t]*$")
_SETEXT = re.compile(r"^ {0,3}(=+|-+)[ \t]*$")
_CODE_SPAN = re.compile(r"(?<!`)(`+)(?!`)((?:(?!\n[ \t]*\n).)+?)(?<!`)\1(?!`)", re.DOTALL)
_COMMENT = re.compile(r"<!--.*?-->", re.DOTALL)


def _blank(match: re.Match[str]) -> str:
    """The matched text as spaces, its line breaks kept (offsets and line numbers stay right)."""
    return re.sub(r"[^\n]", " ", match.group(0))


def _prose_lines(text: str) -> list[str]:
    """The file's lines, those of fenced code blocks (fences included) blanked."""
    lines, fence = text.split("\n"), None
    for number, line in enumerate(lines):
        opening = _FENCE.match(line)
        if fence is None and opening:
            fence = opening.group(1)
            lines[number] = ""
        elif fence is not None:
            closing = _FENCE.match(line)
            if (
                closing
                and closing.group(1)[0] == fence[0]
                and len(closing.group(1)) >= len(fence)
                and not line.strip()[len(closing.group(1)) :].strip()
            ):
                fence = None
            lines[number] = ""
    return lines


def prose(text: str) -> str:
    """The text with fenced code blocks, HTML comments and code spans blanked."""
    text = "\n".join(_prose_lines(text))
    text = _COMMENT.sub(_blank, text)
    return _CODE_SPAN.sub(_blank, text)


def _heading_text(markdown: str) -> str:
    """A heading's text as GitHub renders it (what its slug is made from)."""
    parts = re.split(r"(`+[^`]*?`+)", markdown)
    out = []
    for index, part in enumerate(parts):
        if index % 2:  # a code span: its content, verbatim
            out.append(part.strip("`").strip())
            continue
        part = re.sub(r"!\[([^\]]*)\]\([^)]*\)", "", part)  # images: no text
        part = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", part)  # links: their text
        part = re.sub(r"<[^>]+>", "", part)  # HTML tags
        part = re.sub(r"(?<![\w\\])(__|_)(?=\S)(.+?)(?<=\S)\1(?!\w)", r"\2", part)  # _emphasis_
        out.append(part)
    return "".join(out).strip()


def github_slug(text: str) -> str:
    """GitHub's anchor for a heading's text (github-slugger): lowercase; letters, digits, marks, ``_`` and
    ``-`` kept, other characters removed but spaces, which become hyphens."""
    kept = (
        ch
        for ch in text.lower()
        if ch in " -_" or unicodedata.category(ch)[0] in "LMN" or unicodedata.category(ch) == "Pc"
    )
    return "".join(kept).replace(" ", "-")


def headings(text: str) -> list[str]:
    """The texts of a Markdown file's headings (ATX and setext), in order, outside code blocks."""
    lines, found = _prose_lines(_COMMENT.sub(_blank, text)), []
    for number, line in enumerate(lines):
        atx = _ATX.match(line)
        if atx:
            found.append(_heading_text(atx.group(2) or ""))
            continue
        previous = lines[number - 1] if number else ""
        if (
            _SETEXT.match(line)
            and previous.strip()
            and not _ATX.match(previous)
            and not re.match(r"^ {0,3}([-*+>|]|\d+[.)])(\s|$)", previous)
            and not _SETEXT.match(previous)
        ):
            found.append(_heading_text(previous.strip()))
    return found


def anchors(text: str) -> set[str]:
    """Every anchor of a Markdown file: its headings' slugs (a repeated slug gets -1, -2, ... as on
    GitHub) and its explicit ``<a name>``/``id`` anchors."""
    occurrences: dict[str, int] = {}
    for heading in headings(text):
        slug = original = github_slug(heading)
        while slug in occurrences:
            occurrences[original] += 1
            slug = f"{original}-{occurrences[original]}"
        occurrences[slug] = 0
    return set(occurrences) | set(_HTML_ANCHOR.findall(prose(text)))


@cache
def _git(*args: str) -> tuple[str, ...]:
    return tuple(
        subprocess.run(["git", *args], cwd=ROOT, check=True, capture_output=True, text=True).stdout.split("\0")[:-1]
    )


def _markdown_files() -> list[str]:
    return [path for path in _git("ls-files", "-z", "*.md") if not path.startswith(".venv/")]


@cache
def _present() -> frozenset[str]:
    """The repository's paths, files and folders, that are tracked or untracked but not ignored."""
    files = _git("ls-files", "-z", "--cached", "--others", "--exclude-standard")
    folders = {str(parent) for path in files for parent in Path(path).parents}
    return frozenset(files) | folders


@cache
def _anchors_of(path: str) -> frozenset[str]:
    return frozenset(anchors((ROOT / path).read_text(encoding="utf-8")))


def targets(text: str) -> list[tuple[int, str]]:
    """``(line, target)`` of every link, image and reference definition outside code."""
    text = prose(text)
    found = [
        (match.start(1), match.group(1))
        for pattern in (_INLINE, _REFERENCE, _HTML_LINK)
        for match in pattern.finditer(text)
    ]
    return sorted((text.count("\n", 0, start) + 1, target.strip("<>").strip()) for start, target in found)


def problems(markdown: str) -> list[str]:
    """``file:line: target (why)`` for each broken relative link of one tracked Markdown file."""
    text, broken = (ROOT / markdown).read_text(encoding="utf-8"), []
    folder = posixpath.dirname(markdown) or "."
    for line, target in targets(text):
        if not target or _SCHEME.match(target):
            continue
        path, _, anchor = target.partition("#")
        path = unquote(path.split("?", 1)[0])
        if path:  # relative to the file's folder; a leading / to the repository's root, as on GitHub
            relative = posixpath.normpath(path.lstrip("/") if path.startswith("/") else f"{folder}/{path}")
            if relative == ".." or relative.startswith("../"):
                broken.append(f"{markdown}:{line}: {target} (outside the repository)")
                continue
            if relative not in _present():
                why = "ignored by git" if (ROOT / relative).exists() else "no such file"
                broken.append(f"{markdown}:{line}: {target} ({why})")
                continue
        else:
            relative = markdown
        if anchor and relative.endswith(".md") and (ROOT / relative).is_file():
            if unquote(anchor) not in _anchors_of(relative):
                broken.append(f"{markdown}:{line}: {target} (no heading or anchor #{unquote(anchor)} in {relative})")
    return broken


def test_the_checker_follows_github():
    text = (
        "# Budgets and `tiny` runs\n## Budgets and `tiny` runs\n## Budgets and `tiny` runs\n"
        "Setext: the A/B test\n---\n## What *width* does (Maze3, [RobotArm2](x.md)) -- 2.5%\n"
        '## _Current_ verdicts: n_timesteps\n<a name="by-hand"></a>\n'
        "```\n## not a heading\n[no](missing.md)\n```\n"
        "See `[no](missing.md)` and [yes](#budgets-and-tiny-runs-2) <!-- [no](missing.md) -->\n"
    )
    assert anchors(text) == {
        "budgets-and-tiny-runs",
        "budgets-and-tiny-runs-1",
        "budgets-and-tiny-runs-2",
        "setext-the-ab-test",
        "what-width-does-maze3-robotarm2----25",
        "current-verdicts-n_timesteps",
        "by-hand",
    }
    assert targets(text) == [(6, "x.md"), (13, "#budgets-and-tiny-runs-2")]
    assert targets('[![alt](a.png)](b.md#c) ![x](<d e.png> "title")\n[r]: f.md#g\n') == [
        (1, "a.png"),
        (1, "b.md#c"),
        (1, "d e.png"),
        (2, "f.md#g"),
    ]


@pytest.mark.parametrize("markdown", _markdown_files())
def test_relative_links_resolve(markdown):
    broken = problems(markdown)
    assert not broken, "broken links:\n" + "\n".join(broken)
