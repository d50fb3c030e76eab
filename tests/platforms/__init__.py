"""Tests of app/platforms."""
