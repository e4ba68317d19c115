"""Data-driven modelling: multisines, nonlinear distortion analysis, BLA, subspace and
nonlinear state-space identification (Floren et al. §3.2, §4.1-4.2; Pintelon & Schoukens 2012)."""

from .bla import BLA as BLA
from .bla import bla as bla
from .distortion import DistortionAnalysis as DistortionAnalysis
from .distortion import DistortionSummary as DistortionSummary
from .distortion import distortion_analysis as distortion_analysis
from .distortion import steady_state_periods as steady_state_periods
from .fit import ErrorSpectrum as ErrorSpectrum
from .fit import FitInfo as FitInfo
from .fit import error_spectrum as error_spectrum
from .fit import fit_nlss as fit_nlss
from .fit import relative_rms_error as relative_rms_error
from .multisine import Multisine as Multisine
from .multisine import multisine as multisine
from .nlss import NLSSModel as NLSSModel
from .plant import DUFFING_TABLE_1 as DUFFING_TABLE_1
from .plant import duffing_response as duffing_response
from .subspace import SubspaceError as SubspaceError
from .subspace import SubspaceResult as SubspaceResult
from .subspace import subspace as subspace

__all__ = [
    "multisine", "Multisine", "distortion_analysis", "DistortionAnalysis", "DistortionSummary",
    "steady_state_periods", "bla", "BLA", "subspace", "SubspaceResult", "SubspaceError", "NLSSModel",
    "fit_nlss", "FitInfo", "relative_rms_error", "error_spectrum", "ErrorSpectrum", "duffing_response",
    "DUFFING_TABLE_1",
]
