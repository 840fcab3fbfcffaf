"""The documentation stays true to the code."""
from __future__ import annotations

import re
from pathlib import Path

from nohands.cli import build_parser, reference

ROOT = Path(__file__).resolve().parents[1]


def test_cli_reference_is_generated_from_the_parser():
    assert (ROOT / "docs" / "cli.md").read_text() == reference(), \
        "docs/cli.md is stale: run .venv/bin/python docs/generate_cli.py"


def test_readme_commands_parse():
    """Every `nohands ...` command line in the README's usage block names real options."""
    text = (ROOT / "README.md").read_text()
    parser = build_parser()
    first = text.split("```")[1]
    for line in (x for x in first.strip().splitlines() if "bin/nohands " in x):
        argv = line.split("bin/nohands ", 1)[1].split()
        args = parser.parse_args(argv)
        assert args.command == argv[0]
    blocks = "\n".join(re.findall(r"```sh\n(.*?)```", text, flags=re.S))
    commands = set(re.findall(r"^nohands (\w[\w-]*)", blocks, flags=re.M))
    sub = next(a for a in parser._actions if a.dest == "command")
    assert commands <= set(sub.choices)
