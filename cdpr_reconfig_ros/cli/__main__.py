"""``python -m cdpr_reconfig_ros.cli``: the same as the ``cdpr-reconfig`` console script."""

import sys

from .main import main

sys.exit(main())
