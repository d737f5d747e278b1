"""Generalized super-twisting algorithm and its gain laws  [P eqs. 12-14, 43-44].

Vectorised over axes: every argument is a scalar or an array of the same shape. The
equations live in `auv_control.control.law_kernels` (numba ufuncs, shared with the batch core).
"""
from __future__ import annotations

from auv_control.control import law_kernels as K


def phi1(s, mu1, mu2):
    """phi1 = mu1 |s|^(1/2) sgn(s) + mu2 s  [P eq. 12]."""
    return K.phi1_k(s, mu1, mu2)


def phi2(s, mu1, mu2):
    """phi2 = 1/2 mu1^2 sgn(s) + 3/2 mu1 mu2 |s|^(1/2) sgn(s) + mu2^2 s  [P eq. 12]."""
    return K.phi2_k(s, mu1, mu2)


def k1_rate_iagsta(s, k1, omega, varsigma, mu, k_min, eta_bar):
    """IAGSTA k1_dot: omega sqrt(varsigma/2) sgn(|s| - mu) if k1 > k_min else eta_bar  [P eq. 13]."""
    return K.k1_rate_iagsta_k(s, k1, omega, varsigma, mu, k_min, eta_bar)


def k1_rate_agsta(s, omega, varsigma, mu):
    """AGSTA k1_dot: omega sqrt(varsigma/2) while |s| > mu, else 0 (monotone)  [P eq. 43]."""
    return K.k1_rate_agsta_k(s, omega, varsigma, mu)


def k2_of_k1(k1, eps, beta):
    """k2 = 2 eps k1 + beta + 4 eps^2  [P eq. 14]."""
    return K.k2_of_k1_k(k1, eps, beta)


def gsta_output(s, k1, lambda_, mu1, mu2):
    """v = -k1 phi1(s) + lambda_  [P eq. 12]."""
    return K.gsta_output_k(s, k1, lambda_, mu1, mu2)


def lambda_rate(s, k2, mu1, mu2):
    """lambda_dot = -k2 phi2(s)  [P eq. 12]."""
    return K.lambda_rate_k(s, k2, mu1, mu2)
