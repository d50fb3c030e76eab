from app.viewer import main

raise SystemExit(main())
