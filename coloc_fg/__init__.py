"""coloc-fg: co-located multi-user VR with factor graphs.

Importing the package is light: numpy and scipy only. gtsam, OpenCV, rerun and matplotlib
are imported by the modules that need them, when they are used.
"""

from .errors import ColocError
from .trajectory import Trajectory, associate
from .version import __version__

__all__ = ["ColocError", "Trajectory", "associate", "__version__"]
