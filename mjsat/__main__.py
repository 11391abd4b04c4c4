"""``python -m mjsat`` is the ``mjsat`` command."""

import sys

from mjsat.cli import main

sys.exit(main())
