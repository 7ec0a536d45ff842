"""Progress displays: a live tqdm bar on a terminal, one plain line per update in a log."""

import sys

from tqdm import tqdm


class _Lines:
    """A log stream for tqdm: every refresh on a line of its own (tqdm redraws in place with \\r)."""

    def __init__(self, stream):
        self.stream = stream

    def write(self, text):
        text = text.replace("\r", "").rstrip()
        if text:
            self.stream.write(text + "\n")

    def flush(self):
        self.stream.flush()


def progress_bar(stream=None, every=10.0, **options):
    """A tqdm bar on ``stream`` (default stderr): redrawn live on a terminal, else written as a
    line at most every ``every`` seconds; ``options`` go to tqdm (total, unit, desc, disable...)."""
    stream = sys.stderr if stream is None else stream
    tty = hasattr(stream, "isatty") and stream.isatty()
    return tqdm(file=stream if tty else _Lines(stream), mininterval=0.2 if tty else every,
                dynamic_ncols=tty, ncols=None if tty else 100, **options)
