"""``python -m active_airbag ...``: the ``airbag`` command."""

import sys

from .cli import main

sys.exit(main())
