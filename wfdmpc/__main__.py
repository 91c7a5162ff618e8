import sys

from wfdmpc.io.lifeline import follow_parent_from_env

# First, before the CLI's imports: they take seconds (12 s measured on the loaded 2-core
# machine), and a role whose launcher dies meanwhile must not outlive it (no orphans).
follow_parent_from_env()

from wfdmpc.cli import QUICK_EXIT, command_of, main, quick_exit  # noqa: E402  (see above)

code = main()
if command_of(sys.argv[1:]) in QUICK_EXIT:
    quick_exit(code)
sys.exit(code)
