"""``gaittool browse``: the terminal user interface (textual).

``sessions`` (what is on disk, plain data), ``channels`` and ``views`` (what the panes show,
no textual), ``widgets`` and ``app`` (the textual app). Importing this package imports no
textual; ``gaittool.tui.app`` does.
"""
