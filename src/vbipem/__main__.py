"""``python -m vbipem`` = the ``vbipem`` command."""

import sys

from vbipem.cli import main

sys.exit(main())
