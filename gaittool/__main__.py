"""``python -m gaittool``: the same command line as the ``gaittool`` script."""
from gaittool.cli import run

run()
