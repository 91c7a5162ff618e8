import sys

from wfdmpc.cli import main

sys.exit(main())
