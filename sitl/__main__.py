"""``python -m sitl`` is ``swarmot-sitl``."""

import sys

from sitl.cli import main

sys.exit(main())
