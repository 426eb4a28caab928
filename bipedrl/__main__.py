import sys

from bipedrl.cli import main

sys.exit(main())
