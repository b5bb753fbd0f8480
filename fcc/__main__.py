import sys

from fcc.node import main

sys.exit(main())
