"""``python -m tinfit.cli``: the ``tinfit`` command."""

import sys

from tinfit.cli.main import main

sys.exit(main())
