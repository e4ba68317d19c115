"""Robust layer: uncertainty models, weight fitting, structured singular value analysis and fixed-structure tuning."""

from .mu import MuBound as MuBound
from .mu import RobustAnalysisError as RobustAnalysisError
from .mu import max_singular_value as max_singular_value
from .mu import mu_upper_bound as mu_upper_bound
from .uncertainty import UncertainSystem as UncertainSystem
from .uncertainty import UncertaintyStructureError as UncertaintyStructureError
from .residual import ResidualDynamics as ResidualDynamics
from .residual import residual_dynamics as residual_dynamics
from .inverse_additive import InverseAdditiveUncertainty as InverseAdditiveUncertainty
from .inverse_additive import inverse_additive_uncertainty as inverse_additive_uncertainty
from .weight_fit import WeightFit as WeightFit
from .weight_fit import fit_weight as fit_weight
from .analysis import RobustAnalysis as RobustAnalysis
from .analysis import analyze as analyze
from .analysis import augmented_plant as augmented_plant
from .analysis import llft as llft
from .pid import MIHALY_EXAMPLE as MIHALY_EXAMPLE
from .pid import PIDGains as PIDGains
from .pid import PIDTuning as PIDTuning
from .pid import tune_pid as tune_pid
from .validation import ClosedLoopRun as ClosedLoopRun
from .validation import MonteCarloResult as MonteCarloResult
from .validation import closed_loop_run as closed_loop_run
from .validation import monte_carlo as monte_carlo
