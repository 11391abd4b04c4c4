"""``python -m mjsat`` is the ``mjsat`` command."""

import sys

try:
    from mjsat.cli import main
except KeyboardInterrupt:  # Ctrl-C while the command line loads: one line, as later
    sys.stderr.write("mjsat: interrupted\n")
    sys.exit(130)

sys.exit(main())
