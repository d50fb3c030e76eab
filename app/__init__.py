"""shadelab: flat, Gouraud and Phong shading of one lighting model."""

__version__ = "0.1.0"
