"""`python -m aop` is the `aop` command."""

import sys

from aop.cli import main

sys.exit(main())
