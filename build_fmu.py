"""Build the project's FMUs: ``python build_fmu.py [--out DIR]`` (default ``build/fmu/``).

The same as ``pupu3 build-fmu``; ``fmu_src/builder.py`` says what the build adds to
pythonfmu's output.
"""

from __future__ import annotations

import sys

from pupu3.cli import main

if __name__ == "__main__":
    sys.exit(main(["build-fmu", *sys.argv[1:]]))  # builds only: no FMU binary is loaded
