"""The documentation in ``docs/`` is what the code cites: every citation of a doc points to a file
and a section that exist, every equation number a comment of the core cites is in
``docs/model.md``, and nothing cites the specification files that never were in the
repository."""

import os
import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
SKIP_DIRS = {".git", "target", ".venv", "__pycache__", "node_modules", "out", "runs"}
TEXT_SUFFIXES = {".md", ".rs", ".py", ".pyi", ".toml"}

# The specification files the project was written from live outside the repository; citing
# them sends a reader to a path no clone has. Spelled in pieces so that this file does not
# cite them itself.
STALE = ("shared/" + "spec", "spec/" + "plant", "spec/" + "equations", "equations" + ".md", "plant" + ".md")
STALE_RE = re.compile("|".join(map(re.escape, STALE)))

# Files another change is splitting into directories right now (issue 9, point 4) still cite the
# specification; the citations move with the split and are fixed after it. Empty this once they
# are.
NOT_YET_FIXED: tuple[str, ...] = ()

DOC_LINK = re.compile(r"docs/([A-Za-z0-9_-]+\.md)(#[A-Za-z0-9_-]+)?")
RELATIVE_LINK = re.compile(r"\]\(([A-Za-z0-9_-]+\.md)(#[A-Za-z0-9_-]+)?\)")
EQUATION = re.compile(r"\((\d{1,2}\.\d{1,2})\)")


def text_files():
    for folder, dirs, files in os.walk(ROOT):
        dirs[:] = [d for d in dirs if d not in SKIP_DIRS and not d.startswith(".")]
        for name in files:
            path = pathlib.Path(folder) / name
            if path.suffix in TEXT_SUFFIXES or name == "Makefile":
                yield path.relative_to(ROOT), path.read_text(encoding="utf-8", errors="replace")


def slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces as hyphens."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def anchors(doc: pathlib.Path) -> set[str]:
    headings = re.findall(r"^#{1,6} +(.+)$", doc.read_text(encoding="utf-8"), flags=re.M)
    return {"#" + slug(h) for h in headings}


def test_slug_follows_github():
    assert slug("11.6 The paper's gains") == "116-the-papers-gains"
    assert slug("1. Conventions: frames, state, channels") == "1-conventions-frames-state-channels"
    assert slug("The `paper-surrogate` vehicle") == "the-paper-surrogate-vehicle"


def test_every_doc_citation_names_an_existing_file_and_section():
    broken = []
    for rel, text in text_files():
        links = [(m.group(1), m.group(2), DOCS / m.group(1)) for m in DOC_LINK.finditer(text)]
        if rel.parts[0] == "docs":
            links += [(m.group(1), m.group(2), DOCS / m.group(1)) for m in RELATIVE_LINK.finditer(text)]
        for name, anchor, target in links:
            if not target.is_file():
                broken.append(f"{rel}: docs/{name} does not exist")
            elif anchor and anchor not in anchors(target):
                broken.append(f"{rel}: docs/{name}{anchor} names no heading of it")
    assert not broken, "\n".join(broken)


def test_equation_numbers_cited_in_rust_comments_exist_in_the_model():
    model = set(EQUATION.findall((DOCS / "model.md").read_text(encoding="utf-8")))
    assert {"1.2", "3.2", "7.8", "9.1", "11.9", "12.3"} <= model
    missing = []
    for rel, text in text_files():
        # Only files that cite the model number its equations: elsewhere "(1.5)" is a value.
        if rel.suffix != ".rs" or "docs/model.md" not in text:
            continue
        for line in text.splitlines():
            comment = line.split("//", 1)[1] if "//" in line else ""
            missing += [f"{rel}: ({n})" for n in EQUATION.findall(comment) if n not in model]
    assert not missing, "\n".join(missing)


def test_nothing_cites_the_specification_outside_the_repository():
    stale = [
        f"{rel}:{i}: {line.strip()}"
        for rel, text in text_files()
        if not rel.as_posix().startswith(NOT_YET_FIXED)
        for i, line in enumerate(text.splitlines(), 1)
        if STALE_RE.search(line)
    ]
    assert not stale, "\n".join(stale)
