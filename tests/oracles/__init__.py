"""Suites checked against independent references: the float64 numpy equation, analytic
geometry, exact arithmetic."""
