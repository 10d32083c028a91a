"""pupu3: actuator sizing for the translational 3-PUU parallel robot.

The application on top of the physics packages: the command line (:mod:`pupu3.cli`), the fmpy
driver (:mod:`pupu3.fmi`), the co-simulation (:mod:`pupu3.cosim`), sizing (:mod:`pupu3.sizing`),
sweeps on Dask (:mod:`pupu3.sweep`), pictures and reports (:mod:`pupu3.report`), result files
(:mod:`pupu3.io`). The physics lives in ``pupu3_model`` (robot) and ``motor_models`` (drives),
which know nothing of this package.
"""

from pupu3_model import __version__

__all__ = ["__version__"]
