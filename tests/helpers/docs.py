"""Read the docs as a test reads them: their command lines, their links and their headings.

The README and docs/*.md show dozens of ``python -m symsweep ...`` lines and cross-links; a
renamed config key or a moved heading breaks them silently. ``tests/test_docs.py`` composes
every command line and resolves every link, with what this module pulls out of the Markdown.
"""

from __future__ import annotations

import re
import shlex
import unicodedata
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]

# A line meant to fail (an error shown on purpose) ends in this comment; the test skips it.
FAILS_MARKER = "# fails:"

FENCE = re.compile(r"^\s*(```|~~~)")
CODE_SPAN = re.compile(r"(`+)(.+?)\1")
COMMAND = re.compile(r"(?:\S*/)?python -m symsweep(?:\.[a-z_]+)*\b[^`]*")
LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(([^()\s]+)(?:\s+\"[^\"]*\")?\)")
HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")
PLACEHOLDER = re.compile(r"<([A-Za-z][\w-]*)>")  # <recipe>, <run-id>: what the reader fills in
PLACEHOLDER_WORD = "__placeholder_"
SHELL_OPERATORS = {"&&", "||", ";", "|", ">", ">>", "&", "2>&1", "<"}


@dataclass(frozen=True)
class Command:
    """One ``python -m symsweep...`` invocation as a doc shows it."""

    doc: Path
    line: int
    module: str  # "symsweep", "symsweep.train", ...
    args: tuple[str, ...]
    text: str  # as written, for the failure message
    error: str = ""  # why the line could not even be split into words

    @property
    def where(self) -> str:
        return f"{self.doc.relative_to(ROOT)}:{self.line}: {self.text}"


def _fenced(lines: list[str]) -> list[bool]:
    """For each line, whether it lies inside a fenced code block (fences included)."""
    inside, out = False, []
    for line in lines:
        if FENCE.match(line):
            out.append(True)
            inside = not inside
        else:
            out.append(inside)
    return out


def _logical_lines(lines: list[str], fenced: list[bool]) -> list[tuple[int, str, bool]]:
    """(first line number, text, fenced) with a fenced block's ``\\`` continuations joined."""
    out, i = [], 0
    while i < len(lines):
        text, start = lines[i], i
        while fenced[i] and text.rstrip().endswith("\\") and i + 1 < len(lines) and fenced[i + 1]:
            i += 1
            text = text.rstrip()[:-1] + " " + lines[i].strip()
        out.append((start + 1, text, fenced[start]))
        i += 1
    return out


def _split(snippet: str) -> list[list[str]]:
    """A shell snippet as its simple commands' words (operators split them; redirections and
    what follows them, and comments, are dropped)."""
    lexer = shlex.shlex(snippet, posix=True, punctuation_chars="&|;<>")
    lexer.whitespace_split = True
    lexer.commenters = "#"
    commands: list[list[str]] = [[]]
    skip_next = False
    for word in lexer:
        if skip_next:
            skip_next = False
            continue
        if word in SHELL_OPERATORS or set(word) <= set("&|;<>"):
            if word in (">", ">>", "<"):
                skip_next = True  # the redirection's target
            commands.append([])
        elif not re.fullmatch(r"\d?>&?\d?", word):
            commands[-1].append(word)
    return [c for c in commands if c]


def _commands_in(snippet: str, doc: Path, line: int) -> list[Command]:
    found = []
    try:  # a placeholder's angle brackets are not redirections
        split = _split(PLACEHOLDER.sub(lambda m: f"{PLACEHOLDER_WORD}{m.group(1)}__", snippet))
    except ValueError as e:  # an unclosed quote
        return [Command(doc, line, "symsweep", (), snippet.strip(), f"not a shell line: {e}")]
    for words in split:
        for i in range(len(words) - 2):
            if words[i].endswith("python") and words[i + 1] == "-m" and words[i + 2].split(".")[0] == "symsweep":
                found.append(Command(doc, line, words[i + 2], tuple(words[i + 3:]), snippet.strip()))
                break
    return found


def commands(docs: list[Path] = DOCS) -> list[Command]:
    """Every ``python -m symsweep...`` line in fenced code and in inline code spans, less the
    lines that carry :data:`FAILS_MARKER`."""
    out = []
    for doc in docs:
        lines = doc.read_text().splitlines()
        for number, text, fenced in _logical_lines(lines, _fenced(lines)):
            if FAILS_MARKER in text:
                continue
            if fenced:
                if COMMAND.search(text):
                    out += _commands_in(COMMAND.search(text).group(0), doc, number)
            else:
                for m in CODE_SPAN.finditer(text):
                    if COMMAND.search(m.group(2)):
                        out += _commands_in(COMMAND.search(m.group(2)).group(0), doc, number)
    return out


def slug(heading: str) -> str:
    """GitHub's anchor for a heading (github-slugger): the rendered text lower-cased, every
    character but letters, marks, digits, ``_``, ``-`` and spaces dropped, spaces as ``-``."""
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link reads as its text
    text = re.sub(r"<[^>]+>", "", text).replace("`", "").lower()
    keep = "".join(c for c in text if c in " -_" or unicodedata.category(c)[0] in "LMN")
    return keep.replace(" ", "-")


def anchors(doc: Path) -> set[str]:
    """The anchors of a doc's headings (outside code blocks), with GitHub's ``-1``, ``-2``
    suffixes for repeats."""
    lines = doc.read_text().splitlines()
    seen: Counter[str] = Counter()
    out = set()
    for line, fenced in zip(lines, _fenced(lines), strict=True):
        m = None if fenced else HEADING.match(line)
        if m:
            s = slug(m.group(2))
            out.add(s if not seen[s] else f"{s}-{seen[s]}")
            seen[s] += 1
    return out


def links(doc: Path) -> list[tuple[int, str]]:
    """(line, target) of every Markdown link and image outside code."""
    lines = doc.read_text().splitlines()
    out = []
    for number, (line, fenced) in enumerate(zip(lines, _fenced(lines), strict=True), 1):
        if not fenced:
            out += [(number, m.group(1)) for m in LINK.finditer(CODE_SPAN.sub("", line))]
    return out


def broken_link(doc: Path, target: str) -> str | None:
    """Why a relative link of ``doc`` does not resolve (None if it does, or is not relative)."""
    if re.match(r"[a-z][a-z0-9+.-]*:", target, re.I):  # http:, https:, mailto:
        return None
    path, _, anchor = target.partition("#")
    dest = (doc.parent / path).resolve() if path else doc
    if not dest.exists():
        return f"{path}: no such file"
    if anchor and dest.suffix == ".md" and anchor not in anchors(dest):
        return f"#{anchor}: no such heading in {dest.relative_to(ROOT)}"
    return None


def placeholder(word: str) -> bool:
    """``<recipe>``, ``+train=<recipe>``: a value the reader fills in."""
    return PLACEHOLDER_WORD in word
