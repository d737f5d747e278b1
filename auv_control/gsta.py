"""Generalized super-twisting algorithm and its gain laws  [P eqs. 12-14, 43-44].

Vectorised over axes: every argument is a scalar or an array of the same shape.
"""
from __future__ import annotations

import numpy as np


def phi1(s, mu1, mu2):
    """phi1 = mu1 |s|^(1/2) sgn(s) + mu2 s  [P eq. 12]."""
    return mu1 * np.sqrt(np.abs(s)) * np.sign(s) + mu2 * s


def phi2(s, mu1, mu2):
    """phi2 = 1/2 mu1^2 sgn(s) + 3/2 mu1 mu2 |s|^(1/2) sgn(s) + mu2^2 s  [P eq. 12]."""
    return 0.5 * mu1**2 * np.sign(s) + 1.5 * mu1 * mu2 * np.sqrt(np.abs(s)) * np.sign(s) + mu2**2 * s


def k1_rate_iagsta(s, k1, omega, varsigma, mu, k_min, eta_bar):
    """IAGSTA k1_dot: omega sqrt(varsigma/2) sgn(|s| - mu) if k1 > k_min else eta_bar  [P eq. 13]."""
    return np.where(k1 > k_min, omega * np.sqrt(varsigma / 2.0) * np.sign(np.abs(s) - mu), eta_bar)


def k1_rate_agsta(s, omega, varsigma, mu):
    """AGSTA k1_dot: omega sqrt(varsigma/2) while |s| > mu, else 0 (monotone)  [P eq. 43]."""
    return np.where(np.abs(s) > mu, omega * np.sqrt(varsigma / 2.0), 0.0)


def k2_of_k1(k1, eps, beta):
    """k2 = 2 eps k1 + beta + 4 eps^2  [P eq. 14]."""
    return 2.0 * eps * k1 + beta + 4.0 * eps**2


def gsta_output(s, k1, lam, mu1, mu2):
    """v = -k1 phi1(s) + lambda  [P eq. 12]."""
    return -k1 * phi1(s, mu1, mu2) + lam


def lambda_rate(s, k2, mu1, mu2):
    """lambda_dot = -k2 phi2(s)  [P eq. 12]."""
    return -k2 * phi2(s, mu1, mu2)
