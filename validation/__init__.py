"""Adapters to the reference packages (eikonalfm, tvb-gdist, libigl) and benchmarks against them."""
