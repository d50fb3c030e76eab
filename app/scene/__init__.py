"""The scene: its contract (dataclasses), TOML parsing and validation, the float64 frame
prepared from it, and the mesh each object asks for.
"""
