"""``python -m rtdic``: the ``rtdic`` command (:func:`rtdic.cli.main`)."""

import sys

from rtdic.cli import main

sys.exit(main())
