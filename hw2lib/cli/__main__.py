import sys

from hw2lib.cli import main

sys.exit(main())
