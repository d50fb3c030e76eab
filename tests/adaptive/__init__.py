"""Tests of app/adaptive."""
