"""Small helpers shared by the test modules (imported as ``reference_helpers``; conftest.py puts
this folder on ``sys.path`` so it works with any pytest import mode)."""

from __future__ import annotations

import numpy as np


def rel_frobenius(actual: np.ndarray, expected: np.ndarray) -> float:
    """||actual - expected||_F / ||expected||_F."""
    return float(np.linalg.norm(actual - expected) / np.linalg.norm(expected))


def pair_representatives(frequencies, rtol: float = 1e-8) -> np.ndarray:
    """One value per degenerate x/y pair (checks that consecutive pairs agree to ``rtol``).

    Our undamped results list both members of each pair; the reference lists each pair once.
    """
    freqs = np.asarray(frequencies, dtype=float)
    assert freqs.size % 2 == 0, f"odd number of frequencies, cannot split into x/y pairs: {freqs}"
    first, second = freqs[0::2], freqs[1::2]
    np.testing.assert_allclose(second, first, rtol=rtol, atol=0.0, err_msg="x/y pairs are not degenerate")
    return first
