"""What a long command tells the person running it: each step as it starts and ends, with its
time, and a bar over long loops.

One mechanism for the whole command line: ``kr16-models generate`` reports its derivation
steps with it, ``kr16-models study`` its sections and loops. Everything goes to stderr, so that
stdout keeps only what the command produces.

* A step prints ``[label] title ...`` when it starts and its duration when it ends: on the same
  line if nothing was printed in between, else on a line of its own, ``[label] title: 1.2 s``
  (with ``whole_lines``, for steps run side by side in several processes, only that last line).
* A bar is drawn by tqdm (in the ``plot`` extra) and only on a terminal: in a log file or a
  pipe it stays silent, as it does without tqdm; the loop runs the same either way.

A :class:`Progress` built with ``enabled=False`` prints nothing (library calls, tests).
"""

from __future__ import annotations

import sys
import time
from contextlib import contextmanager

from . import validation


def _is_terminal(stream) -> bool:
    isatty = getattr(stream, "isatty", None)
    try:
        return bool(isatty and isatty())
    except ValueError:  # a closed stream
        return False


class _NoBar:
    """What :meth:`Progress.bar` returns when no bar is drawn: the same calls, doing nothing."""

    def update(self, count: int = 1) -> None:
        pass

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


class Progress:
    """Reports the steps and loops of one command (see the module docstring).

    Parameters
    ----------
    label : str
        Shown in brackets before every line (the robot's name), or nothing if empty.
    enabled : bool
        False: print nothing.
    stream : file, optional
        Where to write (sys.stderr at the time of each write by default).
    whole_lines : bool
        Print each step as one line when it ends (steps of several processes interleave).
    bars : bool, optional
        Draw progress bars; by default only when ``stream`` is a terminal.
    """

    def __init__(self, label: str = "", enabled: bool = True, stream=None,
                 whole_lines: bool = False, bars: bool | None = None):
        label = validation.text(label, "label")
        enabled = validation.flag(enabled, "enabled")
        whole_lines = validation.flag(whole_lines, "whole_lines")
        if bars is not None:
            bars = validation.flag(bars, "bars")
        if stream is not None and not callable(getattr(stream, "write", None)):
            raise TypeError(f"stream: expected a text stream (with write), got "
                            f"{type(stream).__name__}")
        self.label, self.enabled, self.whole_lines = label, enabled, whole_lines
        self._stream, self._bars = stream, bars
        self._started: dict = {}
        # The title whose "title ..." line is still open (its end not yet written), if any.
        self._open: str | None = None

    @property
    def stream(self):
        return self._stream if self._stream is not None else sys.stderr

    @property
    def draws_bars(self) -> bool:
        """Whether :meth:`bar` draws: enabled, tqdm installed and (by default) a terminal."""
        if not self.enabled:
            return False
        if self._bars is None and not _is_terminal(self.stream):
            return False
        if self._bars is False:
            return False
        try:
            import tqdm  # noqa: F401
        except ImportError:
            return False
        return True

    def _prefix(self) -> str:
        return f"[{self.label}] " if self.label else ""

    def _close_line(self) -> None:
        """End an open "title ..." line, so that what follows starts on a line of its own."""
        if self._open is not None:
            print(file=self.stream, flush=True)
            self._open = None

    # Steps ---------------------------------------------------------------------------------
    def begin(self, title: str) -> None:
        """A step starts: print its title (unless ``whole_lines``) and start its clock."""
        validation.text(title, "title")
        self._started[title] = time.perf_counter()
        if not self.enabled or self.whole_lines:
            return
        self._close_line()
        print(f"{self._prefix()}{title} ...", end="", file=self.stream, flush=True)
        self._open = title

    def end(self, title: str) -> float:
        """The step ``title`` ends: print and return its duration (s)."""
        validation.text(title, "title")
        if title not in self._started:
            raise ValueError(f"title: no step {title!r} has begun")
        seconds = time.perf_counter() - self._started.pop(title)
        if self.enabled:
            if self._open == title:
                print(f" {seconds:.1f} s", file=self.stream, flush=True)
                self._open = None
            else:
                self._close_line()
                print(f"{self._prefix()}{title}: {seconds:.1f} s", file=self.stream, flush=True)
        return seconds

    @contextmanager
    def step(self, title: str):
        """``with progress.step(title):`` the block is a step (:meth:`begin`, :meth:`end`).
        A step that raises only ends its open line: the error says what happened."""
        self.begin(title)
        try:
            yield self
        except BaseException:
            if self.enabled:
                self._close_line()
            raise
        self.end(title)

    def message(self, text: str) -> None:
        """One line of its own."""
        validation.text(text, "text")
        if self.enabled:
            self._close_line()
            print(f"{self._prefix()}{text}", file=self.stream, flush=True)

    # Loops ---------------------------------------------------------------------------------
    def bar(self, description: str, total: int):
        """A bar of ``total`` units: call ``update(k)`` as k more are done and ``close()`` at
        the end (or use it as a context manager). A no-op object when nothing is drawn."""
        validation.text(description, "description")
        validation.integer(total, "total", minimum=0)
        if not self.draws_bars:
            return _NoBar()
        from tqdm import tqdm

        self._close_line()
        return tqdm(total=total, desc=f"{self._prefix()}{description}", file=self.stream,
                    leave=False, dynamic_ncols=True)

    def iterate(self, iterable, description: str, total: int | None = None):
        """``for item in progress.iterate(items, "what"):`` the loop with a bar."""
        validation.text(description, "description")
        if total is not None:
            validation.integer(total, "total", minimum=0)
        if total is None:
            try:
                total = len(iterable)
            except TypeError:
                total = None
        if total is None or not self.draws_bars:
            yield from iterable
            return
        with self.bar(description, total) as bar:
            for item in iterable:
                yield item
                bar.update()


#: Prints nothing: the default of library functions that take a ``progress``.
SILENT = Progress(enabled=False)
