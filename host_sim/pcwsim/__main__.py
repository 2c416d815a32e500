from pcwsim.cli import main

raise SystemExit(main())
