"""``python -m pifuzz_rllib.cli``."""

import sys

from pifuzz_rllib.cli import main

sys.exit(main())
