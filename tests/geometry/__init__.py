"""Tests of app/geometry."""
