"""``python -m agr_plan``: the ``agr-plan`` command."""

import sys

from agr_plan.commands import main

sys.exit(main())
