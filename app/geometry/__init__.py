"""Geometry: meshes, built-in shapes, vertex normals, normal encodings, mesh files and transforms.

No GL and no scene: plain numpy arrays in, plain numpy arrays out.
"""
