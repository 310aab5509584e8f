"""``python -m jaxmark ...``: the same command line as ``jaxmark ...`` (:mod:`jaxmark.cli`)."""

import sys

from jaxmark.cli import main

sys.exit(main())
