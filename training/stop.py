"""The stop signal of a run: SIGINT or SIGTERM ends RL after the current step, whole.

Its own module so that everything that listens for it (a run, its runners, a soup, the
benchmark) imports it without importing each other.
"""

from __future__ import annotations

import sys

__all__ = ["STOP", "StopSignal"]


class StopSignal:
    """A stop asked for by SIGINT or SIGTERM while RL runs: the learning loop ends after
    the current step (every file whole), then the run saves a checkpoint. Outside the loop
    (or at a second signal) the signal interrupts at once, as Python's KeyboardInterrupt."""

    def __init__(self) -> None:
        self.requested = False
        self.listening = False

    def handler(self, signum, frame) -> None:
        if self.listening and not self.requested:
            self.requested = True
            print("\nstopping after this step (a checkpoint is saved); signal again to abort",
                  file=sys.stderr, flush=True)
            return
        raise KeyboardInterrupt


#: the one stop signal of this process (the train command installs its handler)
STOP = StopSignal()
