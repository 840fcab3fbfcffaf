"""What the resumable benchmark scripts share: bad input as one line on stderr and exit 2,
reading the JSON-lines rows a run has recorded, where their table goes, and checking a
folder is writable before any long run."""
from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path
from typing import NoReturn


def fail(script: str, message: str) -> NoReturn:
    """One line on stderr and exit 2 (argparse's usage lines left out: pass as
    ``parser.error``, e.g. ``functools.partial(fail, "turn_kink")``)."""
    print(f"{script}: error: {message}", file=sys.stderr)
    sys.exit(2)


def read_rows(script: str, results: Path) -> list[dict]:
    """The rows recorded in ``results`` (none if it does not exist)."""
    if not results.exists():
        return []
    try:
        rows = [json.loads(line) for line in results.read_text().splitlines()]
        if not all(isinstance(row, dict) for row in rows):
            raise TypeError("a line is not a JSON object")
        return rows
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, TypeError) as error:
        fail(script, f"cannot read {results}: {error}")


def table_beside(script: str, results: Path) -> Path:
    """The Markdown table's file for the rows in ``results``: beside it, ``.md`` for its
    suffix (exit with one line if that is ``results`` itself: the table would replace the
    rows, or if ``results`` is a folder)."""
    if results.is_dir():
        fail(script, f"--results {results} is a folder; name a .jsonl file")
    page = results.with_suffix(".md")
    if page == results:
        fail(script, f"--results {results} is where its table goes; name it .jsonl")
    return page


def require_writable(script: str, folder: Path, create: bool = False) -> None:
    """Exit with one line unless a file can be written in ``folder`` (made if ``create``)."""
    try:
        if create:
            folder.mkdir(parents=True, exist_ok=True)
        # a probe of this process' own: two runs of a script in one folder do not race
        with tempfile.NamedTemporaryFile(dir=folder, prefix=f".{script}.", suffix=".probe"):
            pass
    except OSError as error:
        fail(script, f"cannot write in {folder}: {error}")
