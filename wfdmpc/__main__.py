import sys

from wfdmpc.io.lifeline import follow_parent_from_env

# First, before the CLI's imports: they take seconds (12 s measured on the loaded 2-core
# machine), and a role whose launcher dies meanwhile must not outlive it (no orphans).
follow_parent_from_env()

from wfdmpc.cli import main  # noqa: E402  (after the lifeline, see above)

sys.exit(main())
