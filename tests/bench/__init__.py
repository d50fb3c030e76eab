"""Tests of app/bench."""
