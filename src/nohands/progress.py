"""Progress of long work on stderr: stages, and IPOPT iterations."""
from __future__ import annotations

import sys

__all__ = ["Reporter"]


class Reporter:
    """Progress on stderr: stages, and IPOPT iterations every ``every`` iterations."""

    def __init__(self, quiet: bool = False, every: int = 10, stream=None) -> None:
        self.quiet, self.every, self.stream = quiet, every, stream or sys.stderr

    def stage(self, text: str) -> None:
        """Report a stage."""
        if not self.quiet:
            print(text, file=self.stream, flush=True)

    def iteration(self, count: int, objective: float, inf_pr: float, inf_du: float) -> None:
        """Report an IPOPT iteration."""
        if not self.quiet and count % self.every == 0:
            print(f"    iter {count:4d}  objective {objective:11.5e}  infeasibility "
                  f"{inf_pr:8.2e}  dual {inf_du:8.2e}", file=self.stream, flush=True)
