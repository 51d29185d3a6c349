from swarmplay_rt.cli import main

raise SystemExit(main())
