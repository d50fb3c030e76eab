"""The project as a whole: its layers, its docs, its install."""
