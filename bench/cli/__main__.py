"""``python -m monosf.bench.cli``: the ``monosf`` command."""

import sys

from monosf.bench.cli.main import main

sys.exit(main())
