"""``python -m pc_drake.cli``: the ``pc-drake`` command."""

import sys

from pc_drake.cli import main

sys.exit(main())
