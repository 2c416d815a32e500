from pcwtool.cli import main

raise SystemExit(main())
