#!/usr/bin/env python3
"""Documentation and code comments describe the project as it is.

Usage: docs_check.py REPO_ROOT

Exit 0 when clean; exit 1 after printing one line per problem,
``FILE:LINE: TEXT  ['MATCH' -- RULE: WHY]``; exit 2 on bad usage.

What is read
    The files ``git ls-files`` lists in REPO_ROOT (a tree that is not a git
    checkout is walked instead, leaving out ``.git`` and the top-level
    ``build*`` and ``runs`` folders). Of them:

    * prose, every line: ``*.md`` under ``docs/``, and every ``README.md``;
    * comments only: ``*.cpp``, ``*.hpp``, ``*.h``, ``*.c`` (``//`` and
      ``/* */``, string and character literals skipped), ``*.py`` (``#``
      comments and docstrings), ``*.cmake`` and ``CMakeLists.txt`` (``#`` and
      ``#[[ ]]`` comments), ``*.sh`` and ``*.yaml`` / ``*.yml`` (``#``
      comments). A scaffold template ``NAME.EXT.in`` is read as ``NAME.EXT``.

    ``CHANGELOG.md`` is not read: what changed between versions is its subject.
    This file is not read either: it has to name what it looks for.

The rules
    history
        The words "session" / "sessions", used for the project's working
        sessions ("the eighth session's default", "since the ninth session").
        No part of beeloop has sessions of its own, so every use is flagged
        except the phrases in ALLOWED, each a session in another, legitimate
        sense (an X session, a login session), with its reason.
    lent
        "lent" ("no GPU was lent", "the machine lent to us"): how a machine
        was obtained while the project was made.
    hand-over
        "whoever picks this up", "whoever takes over", "notes for whoever",
        "picks this up": notes to the next developer. ("Whoever pressed
        Ctrl-C" is not one and is not flagged.)
    machine path
        An absolute path of one machine's home or work area: ``/work/...``,
        ``/home/USER/...``, ``/root/...``, ``/Users/USER/...``,
        ``C:\\Users\\...``. System paths (``/usr/include``, ``/dev/ttyACM0``,
        ``/etc``, ``/opt``) and scratch paths in examples (``/tmp/t1``,
        ``/shared/t1``, ``/scratch``) are what a user's machine has too, and
        are not flagged. A path inside a longer one (``build/work/``) is not
        flagged.
    issue number
        A reference to an issue tracker the reader does not have:
        "issue #12", "PR #7", "bug #3" (a tracker word before the number),
        "#12's ..." (possessive), "(#13" or "(#13)" (parenthetical), and
        "#12:" (a number that labels what follows). A bare "#3" mid-sentence
        is an ordinary number sign ("FireflySmall #3", "sample #0 and #1")
        and is not flagged; neither are markdown anchors
        (``#1-lucas-kanade``), hex colours (``"#4f7fd0"``) and preprocessor
        lines (``#include``).

Not rules
    "turn N" is not one: a turn is also a yaw turn ("a turn of 0.017 rad",
    the turn prior). Narrative words ("previously", "no longer", "now",
    "earlier") also describe the present ("an earlier request's answer") and
    are left to review.

Registered as the ctest ``docs.no_history``.
"""

from __future__ import annotations

import ast
import io
import os
import re
import subprocess
import sys
import tokenize
from pathlib import Path

SELF = "tests/docs_check.py"

# Sessions in a sense other than the project's history, with why each is legitimate.
ALLOWED = [
    # The X Window System's session: what a desktop login starts.
    re.compile(r"\bX(?:11)? sessions?\b", re.I),
    # A user's login / SSH session on a bench machine (setup instructions).
    re.compile(r"\b(?:login|ssh|desktop|terminal|tmux|screen) sessions?\b", re.I),
    # POSIX process sessions (setsid(2), a session leader, a session id).
    re.compile(r"\bsession (?:leader|id)\b|\bnew session\b|\bsetsid\b", re.I),
    # A SLURM allocation one works in (salloc, srun --pty) is called a session.
    re.compile(r"\b(?:SLURM|salloc|interactive) sessions?\b", re.I),
]

RULES: list[tuple[str, re.Pattern[str]]] = [
    ("history: the project's working sessions; say what the system does, or name the version",
     re.compile(r"\bsessions?\b", re.I)),
    ("lent: how a machine was obtained while the project was made",
     re.compile(r"\blent\b", re.I)),
    ("hand-over: a note to the next developer, not a description of the project",
     re.compile(r"\bwhoever\s+(?:picks|takes\s+over|comes\s+next|continues|inherits)\b"
                r"|\bpicks?\s+(?:this|it)\s+up\b|\bnotes?\s+for\s+whoever\b", re.I)),
    ("machine path: an absolute path of one machine; use a path relative to the repository",
     re.compile(r"(?<![\w.$}~/-])(?:/work(?:/|\b)|/root/|/home/[A-Za-z_][\w.-]*/|/Users/[\w.-]+/)"
                r"|\b[A-Za-z]:\\Users\\")),
    ("issue number: the reader has no tracker; name the bound, check or aim itself",
     re.compile(r"\b(?:issues?|PRs?|pull\s+requests?|bugs?|tickets?|tracker)\s*#\d+\b"
                r"|(?<![\w&/#])#\d+(?:'s|\u2019s)\b"
                r"|\(#\d+(?![\w-])"
                r"|^\s*(?://+|/?\*+|#+)?\s*#\d+\s*:"
                r"|(?<![\w&/#])#\d+:(?!\d)", re.I)),
]

CPP_EXT = {".cpp", ".hpp", ".h", ".c", ".cc", ".hh"}
HASH_EXT = {".sh", ".yaml", ".yml"}


# --- which files -------------------------------------------------------------------------

def list_files(root: Path) -> list[str]:
    try:
        out = subprocess.run(["git", "-C", str(root), "ls-files", "-z"], check=True,
                             capture_output=True).stdout
        return sorted(p for p in out.decode("utf-8", "surrogateescape").split("\0") if p)
    except (OSError, subprocess.CalledProcessError):
        files = []
        for dirpath, dirnames, filenames in os.walk(root):
            rel_dir = Path(dirpath).relative_to(root)
            top = rel_dir == Path(".")
            dirnames[:] = [d for d in dirnames
                           if not (d == ".git" or (top and (d.startswith("build") or d == "runs")))]
            files += [(rel_dir / f).as_posix() for f in filenames]
        return sorted(files)


def kind_of(rel: str) -> str | None:
    """'prose', a comment syntax ('cpp', 'py', 'cmake', 'hash'), or None (not read)."""
    if rel == SELF or rel == "CHANGELOG.md":
        return None
    name = rel.rsplit("/", 1)[-1]
    if name.endswith(".in"):
        name = name[:-3]
    suffix = os.path.splitext(name)[1].lower()
    if name == "README.md" or (rel.startswith("docs/") and suffix == ".md"):
        return "prose"
    if suffix in CPP_EXT:
        return "cpp"
    if suffix == ".py":
        return "py"
    if suffix == ".cmake" or name == "CMakeLists.txt":
        return "cmake"
    if suffix in HASH_EXT:
        return "hash"
    return None


# --- the text to check: (line number, text) pairs ------------------------------------------

def prose_lines(text: str):
    return list(enumerate(text.splitlines(), start=1))


def add_comment(out: dict[int, str], start_line: int, text: str) -> None:
    for i, piece in enumerate(text.split("\n")):
        if piece.strip():
            out[start_line + i] = (out.get(start_line + i, "") + " " + piece).strip()


def cpp_comments(text: str):
    out: dict[int, str] = {}
    i, n, line = 0, len(text), 1
    while i < n:
        c = text[i]
        if c == "\n":
            line += 1
            i += 1
        elif text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            add_comment(out, line, text[i:j])
            i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            add_comment(out, line, text[i:j])
            line += text.count("\n", i, j)
            i = j
        elif c == "R" and text.startswith('"', i + 1) and (i == 0 or not _ident(text[i - 1])
                                                           or text[i - 1] in "u8UL"):
            m = re.match(r'R"([^()\\\s]{0,16})\(', text[i:])
            if not m:
                i += 1
                continue
            end = text.find(")" + m.group(1) + '"', i + m.end())
            j = n if end < 0 else end + len(m.group(1)) + 2
            line += text.count("\n", i, j)
            i = j
        elif c == '"' or (c == "'" and not _digit_separator(text, i)):
            j = i + 1
            while j < n and text[j] != c and text[j] != "\n":
                j += 2 if text[j] == "\\" else 1
            i = j + 1
        else:
            i += 1
    return sorted(out.items())


def _ident(ch: str) -> bool:
    return ch.isalnum() or ch == "_"


def _digit_separator(text: str, i: int) -> bool:
    """A ' inside a number (70'000) is a digit separator, not a character literal."""
    j = i
    while j > 0 and (_ident(text[j - 1]) or text[j - 1] in ".'"):
        j -= 1
    return j < i and text[j].isdigit()


def hash_comments(text: str, cmake: bool):
    """'#' comments of shell, YAML and CMake, with quotes (and CMake's brackets) skipped."""
    out: dict[int, str] = {}
    i, n, line = 0, len(text), 1
    quote = None
    while i < n:
        c = text[i]
        if c == "\n":
            line += 1
            i += 1
            if not cmake:
                quote = None  # shell and YAML strings here stay on one line
            continue
        if quote:
            if c == "\\" and quote == '"':
                i += 2
                continue
            if c == quote:
                quote = None
            i += 1
            continue
        if cmake and c in "[#":
            m = re.match(r"#?\[(=*)\[", text[i:])
            if m:
                end = text.find("]" + m.group(1) + "]", i + m.end())
                j = n if end < 0 else end + len(m.group(1)) + 2
                if c == "#":
                    add_comment(out, line, text[i:j])
                line += text.count("\n", i, j)
                i = j
                continue
        if c == "#" and (cmake or i == 0 or text[i - 1] in " \t\n;") and \
                not (i > 0 and text[i - 1] in "$"):
            j = text.find("\n", i)
            j = n if j < 0 else j
            add_comment(out, line, text[i:j])
            i = j
            continue
        if c in "\"'" and (cmake is False or c == '"'):
            # In YAML and shell an apostrophe inside a word is not a quote.
            if c == "'" and i > 0 and _ident(text[i - 1]):
                i += 1
                continue
            quote = c
        i += 1
    return sorted(out.items())


def py_comments(text: str):
    out: dict[int, str] = {}
    try:
        for tok in tokenize.generate_tokens(io.StringIO(text).readline):
            if tok.type == tokenize.COMMENT:
                add_comment(out, tok.start[0], tok.string)
    except (tokenize.TokenError, SyntaxError):
        return hash_comments(text, cmake=False)
    try:
        tree = ast.parse(text)
    except SyntaxError:
        return sorted(out.items())
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                    and isinstance(body[0].value.value, str):
                add_comment(out, body[0].lineno, body[0].value.value)
    return sorted(out.items())


def lines_to_check(kind: str, text: str):
    if kind == "prose":
        return prose_lines(text)
    if kind == "cpp":
        return cpp_comments(text)
    if kind == "py":
        return py_comments(text)
    return hash_comments(text, cmake=(kind == "cmake"))


# --- the check ---------------------------------------------------------------------------

def problems_in(line_text: str):
    masked = line_text
    for allowed in ALLOWED:
        masked = allowed.sub(lambda m: " " * len(m.group(0)), masked)
    for why, rule in RULES:
        for m in rule.finditer(masked):
            yield m.group(0).strip(), why


def main(argv: list[str]) -> int:
    if len(argv) != 2 or not Path(argv[1]).is_dir():
        print("usage: docs_check.py REPO_ROOT", file=sys.stderr)
        return 2
    root = Path(argv[1]).resolve()
    found = 0
    checked = 0
    for rel in list_files(root):
        kind = kind_of(rel)
        path = root / rel
        if kind is None or not path.is_file():
            continue
        checked += 1
        text = path.read_text(encoding="utf-8", errors="replace")
        for number, line_text in lines_to_check(kind, text):
            for hit, why in problems_in(line_text):
                found += 1
                excerpt = line_text.strip()
                if len(excerpt) > 160:
                    at = max(0, excerpt.find(hit) - 60)
                    excerpt = ("..." if at else "") + excerpt[at:at + 150] + "..."
                print(f"{rel}:{number}: {excerpt}  [{hit!r} -- {why}]")
    if found:
        print(f"docs_check: {found} problem(s) in {checked} files read", file=sys.stderr)
        return 1
    print(f"docs_check: {checked} files read, no history, machine paths or issue numbers")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
