"""``python -m fricjam.cli``, the same as the ``fricjam`` command."""

import sys

from . import main

sys.exit(main())
