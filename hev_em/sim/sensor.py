"""What the battery-management system reports: the true SOE with a bias and seeded noise.

The plant keeps the true E_s; the controller receives soe_meas = clip(SOE + b + n_k, 0, 1)
with n_k ~ N(0, sigma^2) drawn from a generator seeded by (seed, k), so step k reads the same
value offline and in the ROS graph, whatever else was drawn before (docs/model_mismatch.md).
With b = sigma = 0 the reading is E_s itself, bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Largest |bias| and sigma accepted: beyond them no BMS estimate is meant.
MAX_BIAS = 0.2
MAX_SIGMA = 0.1


@dataclass(frozen=True)
class SoeSensor:
    """SOE bias b [-], noise standard deviation sigma [-], and the noise seed."""

    bias: float = 0.0
    sigma: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.bias) and abs(self.bias) <= MAX_BIAS):
            raise ValueError(f"soe_bias {self.bias!r}: must be finite, within +-{MAX_BIAS}")
        if not (math.isfinite(self.sigma) and 0.0 <= self.sigma <= MAX_SIGMA):
            raise ValueError(f"soe_noise_sigma {self.sigma!r}: must lie in [0, {MAX_SIGMA}]")
        if not 0 <= self.seed < 2**63:
            raise ValueError(f"soe_noise_seed {self.seed!r}: must lie in [0, 2^63)")

    @property
    def exact(self) -> bool:
        return self.bias == 0.0 and self.sigma == 0.0

    def read_e_s_j(self, step: int, e_s_j: float, e_cap_j: float) -> float:
        """The stored energy the BMS reports at step k (its SOE times E_cap)."""
        if self.exact:
            return e_s_j
        noise = 0.0
        if self.sigma > 0.0:
            noise = float(np.random.default_rng((self.seed, step)).normal(0.0, self.sigma))
        soe = min(max(e_s_j / e_cap_j + self.bias + noise, 0.0), 1.0)
        return soe * e_cap_j
