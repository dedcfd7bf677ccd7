"""``python -m coloc_fg.cli``: the coloc-fg command."""

import sys

from . import main

sys.exit(main())
