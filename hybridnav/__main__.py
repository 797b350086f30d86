import sys

from hybridnav.cli import main

sys.exit(main())
