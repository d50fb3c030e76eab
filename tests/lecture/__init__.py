"""Tests of app/lecture."""
