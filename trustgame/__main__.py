import sys

from trustgame.cli import main

sys.exit(main())
