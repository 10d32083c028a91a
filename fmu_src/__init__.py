"""The project's FMUs, adapted from the physics packages, never holding physics of their own.

- the pythonfmu slave classes (``pupu3_*_fmu.py``: thin adapters over ``pupu3_model`` and
  ``motor_models``) and the builder that completes and packs them (``builder.py``);
- ``guard/``: the C layer in front of pythonfmu's binary that keeps those FMUs conformant under
  faults (docs/fmus.md);
- ``native/``: the native FMUs, FMI 2.0 and 3.0, whose C is generated with CasADi from the same
  Python functions the slaves call, behind a small FMI glue (docs/native-fmus.md).

Each slave lives in a module of its own with a name unique across the project's FMUs, since
pythonfmu imports a slave by its module name and two FMUs with one module name would collide
in one process.
"""
