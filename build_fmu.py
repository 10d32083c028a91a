"""Build the project's FMUs: ``python build_fmu.py [--out DIR]`` (default ``build/fmu/``), or the
native ones: ``python build_fmu.py --native [--fmi-version 3] [--platforms linux64,win64]``.

The same as ``pupu3 build-fmu``; ``fmu_src/builder.py`` says what the build adds to
pythonfmu's output, docs/native-fmus.md how the native build generates its C.
"""

from __future__ import annotations

import sys

from pupu3.cli import main

if __name__ == "__main__":
    sys.exit(main(["build-fmu", *sys.argv[1:]]))  # builds only: no FMU binary is loaded
