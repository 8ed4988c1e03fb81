"""Benchmarks of sb3_ad3: the paper's claims checked on this implementation (see README.md)."""
