"""Spectral geometry: Laplace–Beltrami operators, their spectra and spectral shape descriptors."""

__all__ = []
