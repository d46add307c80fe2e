"""Ground-truth training data: (start, goal) pairs with speeds."""

from pc_drake.data.pairs import PairData, PairDataConfig, exact_speed_source, generate_pairs

__all__ = ["PairData", "PairDataConfig", "generate_pairs", "exact_speed_source"]
