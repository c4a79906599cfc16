"""Channels of one trial paired left/right for plotting, and the name filter of the channel list.

A results file stores each side as its own channel (``"Rotation LKneeFlex"``,
``"Rotation RKneeFlex"``); the browser plots both sides of one quantity together, so it groups
them under the label with the side letter removed (``"Rotation KneeFlex"``). The side letter is
the channel's ``side`` at the start of a label token (``LKneeFlex``, ``L.Step.Length``).
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Iterable, Mapping

from gaittool.results.data import Channel

_TOKEN = re.compile(r"[^ .]+")


@dataclass(frozen=True)
class ChannelGroup:
    """One quantity with its per-side channels.

    Attributes
    ----------
    name : str
        Label without the side letter (``"Rotation KneeFlex"``); the label itself for ``side ""``.
    labels : dict[str, str]
        Side (``"L"``, ``"R"``, ``""``) -> channel label, left first.
    unit : str
    kind : str
        The channels' kind (``"angle"``, ``"moment"``...).
    """

    name: str
    labels: dict = field(default_factory=dict)
    unit: str = ""
    kind: str = "other"

    def has_cycles(self, channels: Mapping[str, Channel]) -> bool:
        """Whether any side has time-normalised cycles to plot over the gait cycle."""
        return any(channels[label].cycles is not None and len(channels[label].cycles) > 0
                   for label in self.labels.values())

    @property
    def search_text(self) -> str:
        """Lower-case text the filter matches: the group name and every label."""
        return " ".join([self.name, *self.labels.values(), self.kind]).lower()


def strip_side(label: str, side: str) -> str:
    """The label with the side letter removed from the first token that starts with it.

    ``strip_side("Rotation LKneeFlex", "L") == "Rotation KneeFlex"``,
    ``strip_side("L.Step.Length", "L") == "Step.Length"``,
    ``strip_side("Force soleus_r", "R") == "Force soleus"``; a label without such a token is
    returned unchanged (the group then holds only this side).
    """
    if side not in ("L", "R"):
        return label
    for match in _TOKEN.finditer(label):
        token, a, b = match.group(), match.start(), match.end()
        if token == side:
            if b < len(label):  # drop the token and the separator after it
                return label[:a] + label[b + 1:]
            return label[:max(a - 1, 0)]
        if len(token) > 1 and token[0] == side and (token[1].isupper() or token[1].isdigit()):
            return label[:a] + label[a + 1:]
        if len(token) > 2 and token.endswith("_" + side.lower()):  # OpenSim muscle: soleus_r
            return label[:b - 2] + label[b:]
    return label


#: Channel kinds left out of the channel list: scalars, shown in the parameters table instead.
SCALAR_KINDS = ("parameter",)


def group_channels(channels: Mapping[str, Channel]) -> list[ChannelGroup]:
    """Pair the channels left/right, in the order the first side of each group was written.

    Scalar channels (kind ``"parameter"``) are left out. A side-less time series and its per-side
    normalised copies (``"Rotation PelvicTil"``, ``"L.Rotation PelvicTil"``) form one group.
    """
    order: list[str] = []
    members: dict[str, dict[str, str]] = {}
    meta: dict[str, tuple[str, str]] = {}
    for label, channel in channels.items():
        if channel.kind in SCALAR_KINDS:
            continue
        name = strip_side(label, channel.side)
        side = channel.side if channel.side in ("L", "R") else ""
        if name not in members:
            order.append(name)
            members[name] = {}
            meta[name] = (channel.unit, channel.kind)
        if side in members[name]:  # two channels collapse to one name: keep both under their labels
            name = label
            order.append(name)
            members[name] = {}
            meta[name] = (channel.unit, channel.kind)
        members[name][side] = label
    groups = []
    for name in order:
        sides = members[name]
        ordered = {s: sides[s] for s in ("L", "R", "") if s in sides}
        groups.append(ChannelGroup(name=name, labels=ordered, unit=meta[name][0], kind=meta[name][1]))
    return groups


def filter_groups(groups: Iterable[ChannelGroup], query: str) -> list[ChannelGroup]:
    """The groups whose name, labels or kind contain every word of ``query`` (case-insensitive)."""
    words = query.lower().split()
    return [g for g in groups if all(w in g.search_text for w in words)]


def default_group(groups: Iterable[ChannelGroup], channels: Mapping[str, Channel],
                  previous: str | None = None) -> ChannelGroup | None:
    """The group to show first: ``previous`` when the trial has it, else knee flexion, else the
    first group with cycles, else the first group."""
    groups = list(groups)
    if not groups:
        return None
    if previous is not None:
        for g in groups:
            if g.name == previous:
                return g
    for g in groups:
        if g.name.lower().replace(" ", "") == "rotationkneeflex":
            return g
    for g in groups:
        if g.has_cycles(channels):
            return g
    return groups[0]
