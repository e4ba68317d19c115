"""fblin — feedback linearisation of nonlinear systems.

The public API is re-exported here explicitly; importing fblin never imports
matplotlib or an algorithmic-differentiation framework.
"""

from .exceptions import DimensionError as DimensionError
from .exceptions import FblinError as FblinError
from .exceptions import MissingDependencyError as MissingDependencyError
from .exceptions import ModelFileError as ModelFileError
from .exceptions import NotFoundError as NotFoundError
from .exceptions import NotInputAffineError as NotInputAffineError
from .exceptions import RelativeDegreeError as RelativeDegreeError
from .exceptions import SimulationError as SimulationError
from .exceptions import SingularDecouplingError as SingularDecouplingError
from .exceptions import UnsafeExpressionError as UnsafeExpressionError
from .systems.affine import AffineSystem as AffineSystem

__version__ = "0.1.0"
