"""Typed messages of ``gaittool browse``: what the thread workers tell the app.

Workers never touch widgets; they post these (``post_message`` is thread-safe) and the app's
``on_<name>`` handlers update the screen. Consecutive :class:`StageProgress` messages of one
run replace each other in the queue (``can_replace``), so a fast stage cannot flood the UI.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from textual.message import Message

from gaittool.data import TrialResults
from gaittool.tui.sessions import BrowseTree
from gaittool.tui.views import TrialView


@dataclass
class TrialLoaded(Message):
    """A trial's results were read."""

    key: str
    results: TrialResults
    view: TrialView


@dataclass
class TrialChecked(Message):
    """Second pass over a read trial: its parameter rows, and why it is out of date ("" if current)."""

    key: str
    parameters: list
    reason: str


@dataclass
class TrialFailed(Message):
    """A trial's results could not be read: ``problem`` is the sentence to show."""

    key: str
    problem: str


@dataclass
class LoadFinished(Message):
    """Every queued trial was read (or failed); ``keys`` are the trials of this scan."""

    keys: list


@dataclass
class NormativeLoaded(Message):
    """The default normative set was read (``normative`` None: there is none; ``problem`` says why if it failed)."""

    normative: Any
    problem: str


@dataclass
class TreeRefreshed(Message):
    """The folder was looked at again (after a stage run or F5)."""

    tree: BrowseTree


@dataclass
class StageProgress(Message):
    """Progress of a running stage: ``fraction`` of 1 done, now in ``step``."""

    stage: str
    step: str
    fraction: float

    def can_replace(self, message: Message) -> bool:
        """A newer progress report of the same run makes a queued one pointless."""
        return isinstance(message, StageProgress) and message.stage == self.stage


@dataclass
class StageFinished(Message):
    """A stage ran to the end for ``session``; ``output`` is what it wrote (or None)."""

    stage: str
    session: str
    output: Path | None


@dataclass
class StageFailed(Message):
    """A stage stopped with an error; ``problem`` is the sentence to show."""

    stage: str
    session: str
    problem: str
