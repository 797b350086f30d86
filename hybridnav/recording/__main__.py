"""``python -m hybridnav.recording FILE ...`` == ``hybridnav inspect FILE ...`` (an entry
point, like hybridnav/__main__.py: the only modules of a package that may import the CLI)."""

import sys

from hybridnav.cli import main

try:
    sys.exit(main(["inspect", *sys.argv[1:]]))
except SystemExit as e:  # argparse: usage error or --help
    raise SystemExit(e.code if isinstance(e.code, int) else 2) from None
