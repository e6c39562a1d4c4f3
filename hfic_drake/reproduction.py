"""`python -m hfic_drake.reproduction`: the module entry of the studies (hfic_drake.studies)."""

import sys

from .studies.reproduction import main

if __name__ == "__main__":
    sys.exit(main())
