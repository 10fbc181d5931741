"""The console display of a sweep: where it runs, the dashboard, and a rich progress bar
of the cases done, running and failed with the time left."""

from __future__ import annotations

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.text import Text

__all__ = ["SweepDisplay", "FAILED"]

#: statuses counted as failed on the bar
FAILED = ("failed", "lost")


class SweepDisplay:
    """The progress of a sweep on stderr, or nothing when ``quiet``.

    Use as a context manager around the cases' results; :meth:`done` counts one case
    with its status, :meth:`tick` refreshes the running count.
    """

    def __init__(self, total: int, quiet: bool = True, console: Console | None = None):
        self.quiet = quiet
        self.total = total
        self.failed = 0
        self.console = console or Console(stderr=True, highlight=False)
        self.progress = None
        self.task = None

    def say(self, text: str, style: str | None = None) -> None:
        """One line (nothing when quiet)."""
        if not self.quiet:
            self.console.print(Text(text, style=style or ""), soft_wrap=True)

    def __enter__(self) -> SweepDisplay:
        if not self.quiet:
            self.progress = Progress(
                TextColumn("sweep"), BarColumn(), MofNCompleteColumn(),
                TextColumn("done, {task.fields[running]} running, "
                           "{task.fields[failed]} failed"),
                TimeElapsedColumn(), TextColumn("left"), TimeRemainingColumn(),
                console=self.console, transient=False)
            self.progress.__enter__()
            self.task = self.progress.add_task("sweep", total=self.total, running=0,
                                               failed=0)
        return self

    def tick(self, running: int) -> None:
        """Show ``running`` cases running."""
        if self.progress is not None:
            self.progress.update(self.task, running=running)

    def done(self, status: str, running: int) -> None:
        """One more case finished with ``status``."""
        if status in FAILED:
            self.failed += 1
        if self.progress is not None:
            self.progress.update(self.task, advance=1, running=running, failed=self.failed)

    def __exit__(self, *exc) -> None:
        if self.progress is not None:
            self.progress.__exit__(*exc)
