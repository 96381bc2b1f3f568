import sys

from botlab.cli import main

sys.exit(main())
