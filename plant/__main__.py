import sys

from plant.node import main

sys.exit(main())
