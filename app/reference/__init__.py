"""The float64 references the tests and the bench compare against: the lighting equation
in numpy and the analytic ray caster.
"""
