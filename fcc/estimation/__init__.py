"""State estimation from sensor messages only: attitude (complementary filter) and inertial navigation."""

from fcc.estimation.estimator import Estimator, EstimatorConfig, EstimatorCounters

__all__ = ["Estimator", "EstimatorConfig", "EstimatorCounters"]
