"""Progress of long runs and batches on stderr, for the command line and the reproductions."""

from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


class Progress:
    """Progress on stderr: the fraction done of a long single run, ``done/total`` of a batch."""

    def __init__(self, label: str, *, quiet: bool = False) -> None:
        self.label = label
        self.quiet = quiet
        self.tty = sys.stderr.isatty()
        self.start = time.monotonic()
        self.last = 0.0
        self.shown = False

    def _show(self, text: str, *, force: bool = False) -> None:
        now = time.monotonic()
        if self.quiet or (not force and now - self.last < (0.2 if self.tty else 2.0)):
            return
        self.last = now
        self.shown = True
        if self.tty:
            print(f"\r{self.label}: {text}\x1b[K", end="", file=sys.stderr, flush=True)
        else:
            print(f"{self.label}: {text}", file=sys.stderr, flush=True)

    def batch(self, done: int, total: int) -> None:
        """The `simulate_batch` progress callback."""
        elapsed = time.monotonic() - self.start
        eta = f", about {elapsed * (total - done) / done:.0f} s left" if 0 < done < total else ""
        self._show(f"{done}/{total} runs done ({elapsed:.1f} s{eta})", force=done == total)

    def run(self, fraction: float) -> None:
        """The `simulate` progress callback: the fraction of a single run done, shown once the
        run has taken more than a second."""
        elapsed = time.monotonic() - self.start
        if elapsed < 1.0 and not self.shown:
            return
        eta = f", about {elapsed * (1 - fraction) / fraction:.0f} s left" if 0 < fraction < 1 else ""
        self._show(f"{100 * fraction:.0f} % of the run done ({elapsed:.1f} s{eta})", force=fraction >= 1.0 and self.shown)

    def done(self) -> None:
        """Ends the progress line on a terminal."""
        if self.shown and self.tty and not self.quiet:
            print(file=sys.stderr)
