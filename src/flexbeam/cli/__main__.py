"""`python -m flexbeam.cli`: the command line (the same as the `flexbeam` script)."""

import sys

from flexbeam.cli import main

sys.exit(main())
