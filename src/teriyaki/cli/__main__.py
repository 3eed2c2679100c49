"""`python -m teriyaki.cli`, the same as the `teriyaki` console script."""

import sys

from . import main

sys.exit(main())
