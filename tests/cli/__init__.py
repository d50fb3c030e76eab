"""Tests of the shadelab command line (app/cli.py), as a user runs it."""
