"""`python -m hybridlab.cli ...`: the `hybridlab` command."""

from hybridlab.cli.main import main

raise SystemExit(main())
