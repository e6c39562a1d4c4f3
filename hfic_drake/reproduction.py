"""`python -m hfic_drake.reproduction ARGS`: the same as `hfic reproduce ARGS`
(hfic_drake.studies.command)."""

import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main(["reproduce", *sys.argv[1:]]))
