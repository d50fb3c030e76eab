"""Tests of app/scene."""
