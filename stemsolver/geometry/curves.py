"""Polygonal curves measured along their arc length.

A curve is the polygon through its nodes P (n + 1, d).  ``arc_length`` is the
arc length s_i from the first node to node i; ``curve_distance`` compares two
curves at equal arc length, which is how the accuracy study and the tests of the
schemes' orders measure the error of a grown stem P(t, .) against a reference
(both are parameterised by arc length, |P_s| = 1, up to elongation).
"""
from __future__ import annotations

import numpy as np


def arc_length(P: np.ndarray) -> np.ndarray:
    """Arc length s_i of every node of the polygon P, s_0 = 0."""
    return np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))))


def curve_distance(P: np.ndarray, P_ref: np.ndarray) -> float:
    """max_s |P(s) - P_ref(s)| at equal arc length s, the polygon P evaluated at P_ref's nodes
    (where P_ref is the longer curve, P is held at its end)."""
    s, s_ref = arc_length(P), arc_length(P_ref)
    at = np.minimum(s_ref, s[-1])
    Q = np.column_stack([np.interp(at, s, P[:, c]) for c in range(P.shape[1])])
    return float(np.linalg.norm(Q - P_ref, axis=1).max())
