"""``python -m hybridnav.recording FILE ...`` == ``hybridnav inspect FILE ...``."""

import sys

from hybridnav.recording.reader import inspect_main

sys.exit(inspect_main(sys.argv[1:]))
