"""Reference model (numpy, float64), written from docs/MATH.md: the oracle for the C core."""
