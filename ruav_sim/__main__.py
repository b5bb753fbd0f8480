from ruav_sim.runner import main

raise SystemExit(main())
