"""``python -m drumgen.cli``: the ``drumgen`` command."""

from drumgen.cli.main import main

raise SystemExit(main())
