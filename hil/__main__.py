"""``python -m hil`` is ``regen-hil``."""

import sys

from hil.entry import main

sys.exit(main())
