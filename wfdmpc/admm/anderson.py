"""Type-II Anderson acceleration of the ADMM fixed-point map, split between agents and aggregator.

The map is s ↦ T(s) on the stacked agent states s = (s_1..s_N). With f = T(s) − s and the last
few differences ΔT_j, ΔF_j, the accelerated state is s⁺ = T(s) − ΔT γ with
γ = argmin ‖f − ΔF γ‖² + η‖γ‖² (Walker & Ni 2011; Fu, Zhang & Boyd 2019, A2DR). The Gram
matrix ΔFᵀΔF and ΔFᵀf are sums of per-agent inner products, so each agent sends O(memory)
numbers, the aggregator solves the tiny least squares and broadcasts γ; every agent mixes its own
state (its secants: :class:`wfdmpc.admm.batch.AgentBatch`), the aggregator mixes the sums it
needs (the map's sums are linear in s).
"""

from __future__ import annotations

from collections import deque

import numpy as np


class GlobalMixer:
    """The aggregator's side: the summed Gram matrix and the differences of the summed map."""

    def __init__(self, memory: int, regularization: float) -> None:
        self.memory = memory
        self.regularization = regularization
        self.gram = np.zeros((0, 0))
        self.dSum: deque[np.ndarray] = deque(maxlen=memory)
        self.last_sum: np.ndarray | None = None

    def clear(self) -> None:
        self.gram = np.zeros((0, 0))
        self.dSum.clear()

    def reset(self, state_sum: np.ndarray) -> None:
        self.clear()
        self.last_sum = np.array(state_sum, dtype=float)
        self._started = False

    def push(self, T_sum: np.ndarray, gram_row: np.ndarray) -> None:
        """Record the summed map value and the summed Gram row (the rule of the agents' own secants,
        :meth:`wfdmpc.admm.batch.AgentBatch._push`)."""
        if self._started and self.memory > 0:
            self.dSum.append(T_sum - self.last_sum)
            n_old = self.gram.shape[0]
            keep = self.gram[1:, 1:] if n_old == self.memory else self.gram
            k = keep.shape[0] + 1
            if gram_row.size != k:
                raise ValueError(f"Anderson Gram row has {gram_row.size} entries, expected {k}")
            gram = np.zeros((k, k))
            gram[:-1, :-1] = keep
            gram[-1, :] = gram_row
            gram[:, -1] = gram_row
            self.gram = gram
        self._started = True
        self.last_sum = np.array(T_sum, dtype=float)

    def coefficients(self, rhs: np.ndarray) -> np.ndarray:
        """γ of the regularised least squares (empty without memory)."""
        k = self.gram.shape[0]
        if k == 0:
            return np.zeros(0)
        scale = max(float(np.trace(self.gram)) / k, 1e-300)
        A = self.gram + self.regularization * scale * np.eye(k)
        try:
            return np.linalg.solve(A, rhs)
        except np.linalg.LinAlgError:
            return np.linalg.lstsq(A, rhs, rcond=None)[0]

    def mix(self, gamma: np.ndarray) -> np.ndarray:
        """The summed next state Σ T(s) − ΣΔT γ."""
        assert self.last_sum is not None
        s = self.last_sum.copy()
        for g, d in zip(gamma, self.dSum, strict=True):
            s -= g * d
        return s
