import sys

from recospec.cli import main

sys.exit(main())
