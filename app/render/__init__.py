"""Rendering into a moderngl context it is given (never one it creates): programs and their
variants, shader sources, GPU meshes and offscreen targets.
"""
