"""Movement primitives as parametric policies."""
