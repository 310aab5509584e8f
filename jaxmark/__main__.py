"""``python -m jaxmark ...``: the same command line as ``jaxmark ...`` (:mod:`jaxmark.cli`)."""

from jaxmark.cli import run

run()
