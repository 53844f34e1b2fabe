"""``python -m lizard_mj.cli``: the ``lizard-mj`` command."""

import sys

from lizard_mj.cli import main

sys.exit(main())
