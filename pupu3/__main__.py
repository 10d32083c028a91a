"""``python -m pupu3``: the same as the ``pupu3`` command."""

from .cli import run

run()
