"""Nothing in the repository points outside it (docs/README.md): no path into the machine it was written on, no
reference to the design brief it started from but in the docs' history note."""

from __future__ import annotations

import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SKIP_DIRS = frozenset({".git", ".venv", "out", "__pycache__", ".pytest_cache", ".ruff_cache"})
TEXT_SUFFIXES = frozenset({".py", ".md", ".toml", ".txt", ".cfg", ".ini", ".yml", ".yaml", ".json", ".xml", ""})
# Spelled in pieces so that this file does not find itself.
OUTSIDE = ("/" + "work/", "../" + "shared", "reference/" + "notes.md")
BRIEF = "DESIGN" + ".md"
HISTORY_NOTE = Path("docs/README.md")


def text_files() -> list[Path]:
    out = []
    for folder, dirs, files in os.walk(ROOT):
        dirs[:] = [d for d in dirs if d not in SKIP_DIRS and not d.endswith(".egg-info")]  # not into the venv
        # a worktree's .git is a file (its gitdir is outside by nature)
        out += [Path(folder, f) for f in files if Path(f).suffix in TEXT_SUFFIXES and f not in SKIP_DIRS]
    return out


def test_nothing_points_outside_the_repository() -> None:
    found = []
    for path in text_files():
        rel = path.relative_to(ROOT)
        for n, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            if any(s in line for s in OUTSIDE) or (BRIEF in line and rel != HISTORY_NOTE):
                found.append(f"{rel}:{n}: {line.strip()[:100]}")
    assert found == []


def test_the_scan_sees_the_code_and_the_docs() -> None:
    names = {p.relative_to(ROOT).as_posix() for p in text_files()}
    assert {"README.md", "docs/README.md", "pyproject.toml", "fcc/commander.py", ".ci/run"} <= names
