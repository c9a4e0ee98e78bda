"""`python -m flexjoint_gen.cli ...`: the same as the `flexjoint-gen` command."""

import sys

from . import main

sys.exit(main())
