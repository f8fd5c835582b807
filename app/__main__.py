import sys

from sdfc.cli.main import main

sys.exit(main())
