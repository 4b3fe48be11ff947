"""What every solver returns: the sampled solution, its switches and its counts."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class SolverStats:
    """Counts of one integration."""

    n_steps: int = 0
    n_rhs: int = 0
    n_jac: int = 0
    n_lu: int = 0
    n_events: int = 0
    n_lock: int = 0
    n_break: int = 0
    n_reverse: int = 0
    n_restarts: int = 0
    n_rhs_jac: int = 0          # RHS calls spent on Jacobians (not in n_rhs)

    def as_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class Trajectory:
    """Samples of the solution on the output grid, with the clutch mode at each sample."""

    t: np.ndarray
    y: np.ndarray                 # (n_samples, N_STATES), disc slots valid in both modes
    mode: np.ndarray              # SLIP / STUCK per sample
    direction: np.ndarray         # slip direction per sample
    switches: list = field(default_factory=list)   # (t, kind) with kind lock/break/reverse
    stats: SolverStats = field(default_factory=SolverStats)
    final_energy_j: float = 0.0   # mechanical energy at the end (for the balance)
    final_y: np.ndarray | None = None
    # per sample, if the solver computed them: driveline.SIGNAL_NAMES (+ "pedal_travel",
    # "throttle") -> array
    signals: dict | None = None
