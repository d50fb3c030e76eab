"""Tests of app/render."""
