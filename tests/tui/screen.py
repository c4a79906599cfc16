"""The screen of a running app as text (the equivalent of a snapshot test that can say what is wrong)."""
from __future__ import annotations


def screen_lines(app) -> list[str]:
    """The characters on screen, one string per terminal row (colours and styles dropped)."""
    return [strip.text for strip in app.screen._compositor.render_strips()]


def screen_text(app) -> str:
    """:func:`screen_lines` joined by newlines."""
    return "\n".join(screen_lines(app))
