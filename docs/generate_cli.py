"""Write docs/cli.md from the command's parser: ``.venv/bin/python docs/generate_cli.py``."""
from pathlib import Path

from nohands.cli import reference

Path(__file__).with_name("cli.md").write_text(reference())
