"""``python -m railcosim``: the command line, as the ``railcosim`` command."""

import sys

from railcosim.cli import main

sys.exit(main())
