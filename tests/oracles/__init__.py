"""NumPy reference implementations (oracles) used by the kernel parity tests."""
