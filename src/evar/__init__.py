"""evar: evidential active recognition in an embodied 3-D world.

Layers, each importing only those above it: ``evidence`` (opinions, fusion, EDL loss),
``world`` (procedural MuJoCo apartments, rendering, episodes, the Gymnasium env),
``recognition``, ``agents``, ``evaluation`` and the thin ``cli``.
"""

from evar.errors import EvarError

__version__ = "0.1.0"

__all__ = ["EvarError", "__version__"]
