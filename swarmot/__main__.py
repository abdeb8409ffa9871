from swarmot.cli import main

raise SystemExit(main())
